"""Therapist-recorded movements (004 IV.A.1): record in arm coordinates, store, replay on any arm.

004 defines a movement by a therapist moving the patient's arm with iPAM attached and passive; iPAM
records the arm coordinates q_p, and because they do not depend on the segment lengths the same
recording is replayed on arms of other sizes (FK with that arm's L_u1, L_u2, L_l).

- ``hand_to_mouth_script``: the scripted therapist's intention for 004 Fig. 4's hand-to-mouth
  movement (004 gives no numbers; the shape is read from its text and Fig. 6): out from the rest
  pad and back, mainly shoulder flexion (theta4) and elbow flexion (theta6), the elbow's flexion
  concentrated about the midpoint, a little abduction, internal rotation, and shoulder elevation
  and protraction within 004 VI's +-20 mm.
- ``record_passive``: 004's procedure. The robots are passive, eq. 5 with no stiffness (a pure
  joint-space damper at Table IV's damping: they follow the cuff forces), while the scripted therapist
  moves the arm with their hands (a PD on the arm's coordinates toward the script, with the arm's
  weight held, applied as joint torques); the recording is eq. 4's estimate of q from the robots'
  orthosis positions, as iPAM records it, so it carries eq. 4's error from the cuffs' deflection.
- ``record_therapist``: the variant with the therapist leading the robots' orthosis centres along the
  script (the robots in position mode), kept beside it: the committed recording was made with it.
- ``Movement``: a recording (rate, samples) with linear interpolation, to and from YAML.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from ..config import ConfigError, config_path
from .arm_model import JOINTS, N_JOINTS, PRISMATIC, jt_ik

HAND_TO_MOUTH_FILE = "ipam_hand_to_mouth.yaml"   # the committed recording (on the P50M arm)
DEG = np.pi / 180


@dataclass(frozen=True)
class Movement:
    """A movement in arm coordinates sampled at ``rate`` Hz: q (n, 6) in m and rad."""

    name: str
    rate: float
    q: np.ndarray
    source: str = ""

    def __post_init__(self) -> None:
        q = np.asarray(self.q, float)
        if q.ndim != 2 or q.shape[1] != N_JOINTS or len(q) < 2:
            raise ConfigError(f"movement {self.name!r}: samples must be (n >= 2, {N_JOINTS}), got {q.shape}")
        if not np.all(np.isfinite(q)):
            raise ConfigError(f"movement {self.name!r}: samples must be finite")
        if not self.rate > 0:
            raise ConfigError(f"movement {self.name!r}: rate must be > 0, got {self.rate}")

    @property
    def duration(self) -> float:
        return (len(self.q) - 1) / self.rate

    def at(self, t: np.ndarray) -> np.ndarray:
        """q_p at times t (s), linear between samples, held at the ends."""
        t = np.asarray(t, float)
        grid = np.arange(len(self.q)) / self.rate
        return np.stack([np.interp(t, grid, self.q[:, j]) for j in range(N_JOINTS)], axis=-1)

    # -- storage: m for d1, d2 and degrees for the rest, as 004 writes them -------------------------
    def to_plain(self) -> dict:
        scale = np.where(PRISMATIC, 1.0, 1 / DEG)
        return {"name": self.name, "rate": float(self.rate), "source": self.source, "joints": list(JOINTS),
                "units": ["m" if p else "deg" for p in PRISMATIC],
                "samples": [[round(float(v), 9) for v in row] for row in self.q * scale]}

    @classmethod
    def from_plain(cls, data: dict) -> Movement:
        if not isinstance(data, dict):
            raise ConfigError("movement: expected a mapping")
        expected = {"name", "rate", "source", "joints", "units", "samples"}
        if set(data) != expected:
            raise ConfigError(f"movement: keys must be {sorted(expected)}, got {sorted(data)}")
        if list(data["joints"]) != list(JOINTS):
            raise ConfigError(f"movement: joints must be {list(JOINTS)}, got {data['joints']}")
        q = np.asarray(data["samples"], float) * np.where(PRISMATIC, 1.0, DEG)
        return cls(str(data["name"]), float(data["rate"]), q, str(data["source"]))

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.to_plain(), sort_keys=False, default_flow_style=None, width=200)

    @classmethod
    def load(cls, path: str | Path | None = None) -> Movement:
        """A Movement YAML (default: the committed recording); ConfigError, one line, for one that is not
        (malformed YAML, wrong keys or values)."""
        path = Path(path or config_path(HAND_TO_MOUTH_FILE))
        try:
            return cls.from_plain(yaml.safe_load(path.read_text()))
        except (yaml.YAMLError, ConfigError, TypeError, ValueError) as exc:
            raise ConfigError(f"{path}: not a movement file: {' '.join(str(exc).split())}") from None


def hand_to_mouth_script(t: np.ndarray, duration: float, rest_q: np.ndarray) -> np.ndarray:
    """The scripted therapist's hand-to-mouth path from ``rest_q`` and back (m, rad), (len(t), 6)."""
    s = np.clip(np.asarray(t, float) / duration, 0.0, 1.0)
    broad = np.sin(np.pi * s) ** 2      # shoulder: leads at the start, returns last
    narrow = np.sin(np.pi * s) ** 4     # elbow: concentrated about the midpoint
    delta = np.stack([0.015 * broad, 0.015 * broad, 10 * DEG * broad, 65 * DEG * broad, -35 * DEG * narrow,
                      90 * DEG * narrow], axis=-1)
    return np.asarray(rest_q, float) + delta


# The scripted therapist's hands (record_passive): a PD on the arm coordinates (d1, d2 in N/m; the
# rotations in N m/rad), stiff enough to lead the arm against its Table V impedance and the robots'
# damping, with damping ratios below 1 as a person's hands have. Stated assumptions.
THERAPIST_KP = np.array([2e4, 2e4, 200.0, 200.0, 200.0, 60.0])
THERAPIST_ZETA = np.array([1.0, 1.0, 0.3, 0.3, 0.3, 0.15])


def _sample_ticks(rate: float, h: float) -> int:
    ticks = int(round(1.0 / (rate * h)))
    if abs(ticks * rate * h - 1.0) > 1e-9:
        raise ValueError(f"record rate {rate} Hz must divide the control rate {1 / h:g} Hz")
    return ticks


def record_passive(physics, duration: float, rate: float, name: str = "hand_to_mouth") -> tuple[Movement, dict]:
    """Record the scripted therapist's movement with the robots passive (004 IV.A.1; module docstring):
    eq. 5 with K = 0 at Table IV's damping, the therapist's PD (THERAPIST_KP, THERAPIST_ZETA) plus the
    arm's gravity torques moving the arm along the script. Stores eq. 4's estimate at ``rate``; also
    returns, at the same instants, the script, the true coordinates and the peak orthosis force."""
    from .loop import LoopState, loop_params, run_ticks

    h = physics.dt
    n = int(round(duration / h))
    ticks_per_sample = _sample_ticks(rate, h)
    script = hand_to_mouth_script(np.arange(n + 1) * h, duration, physics.start_q)
    kd = 2.0 * np.sqrt(THERAPIST_KP) * THERAPIST_ZETA

    def therapist(p, tick: int) -> np.ndarray:
        return p.gravity_torques() + THERAPIST_KP * (script[tick + 1] - p.arm_q()) - kd * p.arm_qd()

    physics.reset()
    damping, _ = physics.cfg.assistance.table_iv(np.ones(N_JOINTS))
    log = run_ticks(physics, LoopState.start(physics), loop_params(physics, watchdog_on=False),
                    np.repeat(physics.start_q[None], n, 0), damping, np.zeros(N_JOINTS), external=therapist)
    if not np.all(np.isfinite(log.q_true)):
        raise RuntimeError("the passive recording went unstable (non-finite arm coordinates)")
    keep = slice(ticks_per_sample - 1, None, ticks_per_sample)
    samples = np.vstack([physics.start_q, log.q_est[keep]])
    movement = Movement(name, rate, samples, source=f"scripted therapist, iPAM passive (eq. 5, K = 0), arm "
                        f"L_u1={physics.arm.upper_arm:.3f} m")
    return movement, {"script": script[::ticks_per_sample], "q_true": np.vstack([physics.start_q, log.q_true[keep]]),
                      "peak_force": float(np.abs(log.force).max())}


def record_therapist(physics, duration: float, rate: float, name: str = "hand_to_mouth") -> tuple[Movement, dict]:
    """Record the scripted therapist's movement: the therapist leads the robots' orthosis centres along
    the script (FK of the script's coordinates, the robots in position mode) while the arm's own
    impedance and weight act on the cuffs; what is stored is eq. 4's estimate of q from the robots'
    orthosis positions at ``rate``, as iPAM records it. Also returns, at the same instants, the script
    and the true arm coordinates (for the tests)."""
    h = physics.dt
    n = int(round(duration / h))
    ticks_per_sample = _sample_ticks(rate, h)
    script = hand_to_mouth_script(np.arange(n + 1) * h, duration, physics.start_q)
    control = physics.cfg.control
    physics.reset()
    q_est, q_true = [physics.start_q.copy()], [physics.arm_q()]
    estimate, robot_cmd = physics.start_q.copy(), physics.q_robot_seed.copy()
    for tick in range(n):
        robot_cmd = physics.robot_targets(script[tick + 1], robot_cmd)
        physics.set_robot_targets(robot_cmd)
        physics.step()
        estimate, _, _ = jt_ik(physics.robot_orthosis_positions(), estimate, physics.arm, control.ik_gain,
                               control.ik_tol, control.ik_iters_per_tick)
        if (tick + 1) % ticks_per_sample == 0:
            q_est.append(estimate.copy())
            q_true.append(physics.arm_q())
    movement = Movement(name, rate, np.array(q_est), source=f"scripted therapist leading iPAM, arm "
                        f"L_u1={physics.arm.upper_arm:.3f} m")
    return movement, {"script": script[::ticks_per_sample], "q_true": np.array(q_true)}
