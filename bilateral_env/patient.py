"""The simulated patient: passive impedance, voluntary effort toward an intended hand path,
spasticity, tremor and a reaction delay, acting through each arm's joint torques.

- passive (Brunnstrom 5, 000 II.C.1): no voluntary force. The arm's passive stiffness (004 Table V)
  pulls toward a rest posture that relaxes toward the arm's own posture (``relax_time``), its passive
  damping (MuJoCo joint damping) and its inertia load the handle, as does the share of its weight the
  patient does not carry (``gravity_support``).
- active (stage 6): the intended path departs from the reference by smooth bounded bumps; the patient
  pushes toward it with a hand-space impedance (stiffness, damping), bounded by the comfortable force
  (000 II.C.2), using hand feedback delayed by ``reaction_delay``.
- self (stage 7): the intended path is the square drawn with minimum-jerk sides.
The affected arm (slave) has its stage's strength, spasticity and tremor.

The voluntary hand force F becomes joint torques J_hand^T F (004 eq. 6 in reverse). All of this is
updated at ``neural_rate``; the physics in between holds the torques (muscles are low-pass).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .arm import dof_parameters
from .config import ConfigError, bounds, config_path, from_mapping, load_yaml
from .kernels import patient_torques


@dataclass(frozen=True)
class PassiveImpedance:
    stiffness: tuple[float, float, float, float, float, float, float] = field(metadata=bounds(0.0, 500.0))
    damping: tuple[float, float, float, float, float, float, float] = field(metadata=bounds(0.0, 50.0))
    relax_time: float = field(metadata=bounds(0.001, 100.0))
    swivel_stiffness: float = field(metadata=bounds(0.0, 100.0))
    postural_stiffness: tuple[float, float, float, float, float, float, float] = field(metadata=bounds(0.0, 500.0))


@dataclass(frozen=True)
class Voluntary:
    hand_stiffness: float = field(metadata=bounds(0.0, 5000.0))
    hand_damping: float = field(metadata=bounds(0.0, 500.0))
    max_force: float = field(metadata=bounds(0.0, 200.0, open_lo=True))
    force_noise_cv: float = field(metadata=bounds(0.0, 1.0))        # signal-dependent motor noise
    force_noise_time: float = field(metadata=bounds(0.001, 10.0))   # s, its correlation time


@dataclass(frozen=True)
class SubjectVariation:
    """Seed-independent, subject-specific factors (drawn once per subject id) on the population values."""

    hand_stiffness_factor: tuple[float, float] = field(metadata=bounds(0.1, 10.0))
    relax_time_factor: tuple[float, float] = field(metadata=bounds(0.1, 10.0))
    force_noise_factor: tuple[float, float] = field(metadata=bounds(0.0, 10.0))


@dataclass(frozen=True)
class ActiveIntention:
    amplitude_range: tuple[float, float] = field(metadata=bounds(0.0, 0.2))
    bump_duration_range: tuple[float, float] = field(metadata=bounds(0.1, 60.0))
    bumps_per_minute: float = field(metadata=bounds(0.0, 60.0))
    out_of_plane_fraction: float = field(metadata=bounds(0.0, 1.0))
    wobble_rms: float = field(metadata=bounds(0.0, 0.1))            # m, continuous exploration
    wobble_frequency: float = field(metadata=bounds(0.01, 5.0))     # Hz, its centre frequency


@dataclass(frozen=True)
class SensorModel:
    noise_std: float = field(metadata=bounds(0.0, 20.0))
    bias_std: float = field(metadata=bounds(0.0, 20.0))
    filter_cutoff: float = field(metadata=bounds(0.1, 250.0))


@dataclass(frozen=True)
class ArmProfile:
    strength: float = field(metadata=bounds(0.0, 2.0))
    gravity_support: float = field(metadata=bounds(0.0, 1.0))
    tremor_amplitude: float = field(metadata=bounds(0.0, 20.0))
    tremor_frequency: float = field(metadata=bounds(0.1, 20.0))
    spasticity_gain: float = field(metadata=bounds(0.0, 20.0))
    spasticity_threshold: float = field(metadata=bounds(0.0, 10.0))


@dataclass(frozen=True)
class PatientConfig:
    passive: PassiveImpedance
    voluntary_joints: tuple[int, ...] = field(metadata=bounds(0, 6))
    neural_rate: float = field(metadata=bounds(1.0, 500.0))
    reaction_delay: float = field(metadata=bounds(0.0, 0.5))
    reflex_delay: float = field(metadata=bounds(0.0, 0.5))
    voluntary: Voluntary
    active_intention: ActiveIntention
    sensor: SensorModel
    unaffected: ArmProfile
    stages: dict[str, ArmProfile]
    subject_variation: SubjectVariation

    @classmethod
    def load(cls, path: str | Path | None = None) -> PatientConfig:
        return from_mapping(cls, load_yaml(path or config_path("patient.yaml")), "patient.yaml")

    def stage(self, stage: int) -> ArmProfile:
        if str(stage) not in self.stages:
            raise ConfigError(f"unknown Brunnstrom stage {stage!r}; stages in the config are "
                              f"{sorted(int(s) for s in self.stages)}")
        return self.stages[str(stage)]


def subject_rng(subject_id: str) -> np.random.Generator:
    """A generator fixed by the subject id alone: subject-specific traits that no episode seed changes."""
    digest = hashlib.sha256(subject_id.encode()).digest()
    return np.random.default_rng(int.from_bytes(digest[:8], "little"))


def subject_traits(variation: SubjectVariation, subject_id: str) -> dict[str, float]:
    """Subject-specific factors, uniform within each configured range, fixed by the subject id."""
    rng = subject_rng(subject_id + "/traits")
    return {name: float(rng.uniform(*getattr(variation, name))) for name in
            ("hand_stiffness_factor", "relax_time_factor", "force_noise_factor")}


def motor_noise(n: int, cv: float, correlation_time: float, dt: float, rng: np.random.Generator) -> np.ndarray:
    """Signal-dependent motor noise (Harris & Wolpert 1998): a relative force error per arm, (n, 2),
    a first-order Gauss-Markov process with standard deviation ``cv`` and the given correlation time."""
    a = np.exp(-dt / correlation_time)
    white = rng.normal(0.0, cv * np.sqrt(1 - a * a), (n, 2))
    out = np.empty((n, 2))
    x = rng.normal(0.0, cv, 2)
    for i in range(n):
        x = a * x + white[i]
        out[i] = x
    return out


def raised_cosine_bumps(t: np.ndarray, onsets: np.ndarray, durations: np.ndarray,
                        directions: np.ndarray) -> np.ndarray:
    """Sum of bumps (1 - cos)/2 over [onset, onset + duration], each along a 3-D direction; (T, 3)."""
    s = (t[:, None] - onsets[None, :]) / durations[None, :]
    inside = (s >= 0) & (s <= 1)
    shape = np.where(inside, 0.5 * (1 - np.cos(2 * np.pi * np.clip(s, 0, 1))), 0.0)
    return shape @ directions


def active_deviation(t: np.ndarray, cfg: ActiveIntention, amplitude: float, plane_axes: tuple[int, int],
                     rng: np.random.Generator) -> np.ndarray:
    """The active protocol's departure from the reference: smooth, bounded by ``amplitude`` (m)."""
    duration = float(t[-1]) if len(t) else 0.0
    n = max(1, int(round(cfg.bumps_per_minute * duration / 60.0)))
    lo, hi = cfg.bump_duration_range
    widths = rng.uniform(lo, hi, n)
    # Bumps are spread over the exercise without overlapping, so the sum stays within the amplitude.
    slots = np.linspace(0.0, max(duration - hi, 0.0), n + 1)
    onsets = slots[:-1] + rng.uniform(0, 1, n) * np.maximum(np.diff(slots) - widths + (hi - lo), 0.0)
    onsets = np.minimum(onsets, np.maximum(duration - widths, 0.0))
    directions = np.zeros((n, 3))
    angle = rng.uniform(0, 2 * np.pi, n)
    directions[:, plane_axes[0]] = np.cos(angle)
    directions[:, plane_axes[1]] = np.sin(angle)
    normal = 3 - plane_axes[0] - plane_axes[1]
    directions[:, normal] = cfg.out_of_plane_fraction * rng.uniform(-1, 1, n)
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    bumps = raised_cosine_bumps(t, onsets, widths, directions * amplitude * rng.uniform(0.5, 1.0, n)[:, None])
    return bumps + wobble(t, cfg.wobble_rms, cfg.wobble_frequency, plane_axes, rng)


def wobble(t: np.ndarray, rms: float, frequency: float, plane_axes: tuple[int, int], rng: np.random.Generator,
           n_components: int = 6) -> np.ndarray:
    """A continuous smooth departure in the exercise plane: sums of sinusoids with random phases and
    frequencies in [0.5, 1.5] x ``frequency``, of total RMS ``rms`` per axis (the patient keeps
    pushing, 000 II.C.2, rather than only now and then). Faded in over 2 s so the episode starts at rest."""
    out = np.zeros((len(t), 3))
    for axis in plane_axes:
        f = rng.uniform(0.5, 1.5, n_components) * frequency
        phase = rng.uniform(0, 2 * np.pi, n_components)
        waves = np.sin(2 * np.pi * f[None] * t[:, None] + phase[None])
        out[:, axis] = rms * np.sqrt(2.0 / n_components) * waves.sum(axis=1)
    ramp = np.clip(t / 2.0, 0.0, 1.0)[:, None]  # fade in over 2 s
    return out * ramp


class PatientModel:
    """One episode's patient: constant arrays precomputed, torques from physics readouts only.

    ``torques`` is called at the neural rate with the hands' positions, the arm postures and dof
    velocities, the hand Jacobians, the shoulder and elbow centres and the upper arms' rotational
    Jacobians of the two arms (unaffected, affected); kernels.arm_readouts gathers them from MjData.
    The arithmetic is compiled (kernels.patient_torques).
    """

    def __init__(self, cfg: PatientConfig, profiles: tuple[ArmProfile, ArmProfile], neural_dt: float,
                 q_rest: np.ndarray, intended: np.ndarray | None, rng: np.random.Generator, n_ticks: int,
                 subject_id: str):
        self.h = neural_dt
        traits = subject_traits(cfg.subject_variation, subject_id)
        # Stiffnesses are given per 002 angle (configs/patient.yaml); the torques act on the dofs.
        self.stiffness = dof_parameters(cfg.passive.stiffness)[None].repeat(2, 0)
        self.postural = dof_parameters(cfg.passive.postural_stiffness)[None].repeat(2, 0)
        self.relax = float(1.0 - np.exp(-neural_dt / (cfg.passive.relax_time * traits["relax_time_factor"])))
        self.q_rest = np.array(q_rest, dtype=float)
        self.q_eq = self.q_rest.copy()
        self.spastic_gain = np.array([p.spasticity_gain for p in profiles])
        self.spastic_threshold = np.array([p.spasticity_threshold for p in profiles])
        self.strength = np.array([p.strength for p in profiles])
        self.tremor_amp = np.array([p.tremor_amplitude for p in profiles])
        self.tremor_omega = 2 * np.pi * np.array([p.tremor_frequency for p in profiles])
        self.tremor_phase = rng.uniform(0, 2 * np.pi, 2)
        direction = rng.normal(size=(2, 3))
        self.tremor_dir = direction / np.linalg.norm(direction, axis=1, keepdims=True)
        vol = cfg.voluntary
        self.voluntary = replace(vol, hand_stiffness=vol.hand_stiffness * traits["hand_stiffness_factor"])
        self.force_noise = motor_noise(n_ticks, vol.force_noise_cv * traits["force_noise_factor"],
                                       vol.force_noise_time, neural_dt, rng)
        self.voluntary_mask = np.isin(np.arange(7), cfg.voluntary_joints)
        self.reaction_lag = int(round(cfg.reaction_delay / neural_dt))
        self.reflex_lag = int(round(cfg.reflex_delay / neural_dt))
        self.intended = np.zeros((0, 2, 3)) if intended is None else np.ascontiguousarray(intended, dtype=float)
        self.intended_vel = np.gradient(self.intended, neural_dt, axis=0) if len(self.intended) > 1 \
            else np.zeros_like(self.intended)
        self.hand_hist = np.zeros((n_ticks, 2, 3))
        self.hand_vel_hist = np.zeros((n_ticks, 2, 3))
        self.qd_hist = np.zeros((n_ticks, 2, 7))
        self.tick = 0
        self.swivel_stiffness = cfg.passive.swivel_stiffness
        self.swivel_rest = np.full(2, np.nan)   # set by the first tick
        self._vol_gains = np.array([self.voluntary.hand_stiffness, vol.hand_damping, vol.max_force])
        self._tau = np.zeros((2, 7))

    def arrays(self) -> tuple:
        """Parameters and state in the order of kernels.patient_torques (after the readouts)."""
        return (self.stiffness, self.postural, self.relax, self.q_rest, self.swivel_stiffness, self.spastic_gain,
                self.spastic_threshold, self.strength, self.tremor_amp, self.tremor_omega, self.tremor_phase,
                self.tremor_dir, self._vol_gains, self.force_noise, self.voluntary_mask, self.reaction_lag,
                self.reflex_lag, self.intended, self.intended_vel, self.q_eq, self.hand_hist, self.hand_vel_hist,
                self.qd_hist, self.swivel_rest, self._tau)

    def torques(self, hands: np.ndarray, q: np.ndarray, qd: np.ndarray, jac: np.ndarray, joints: np.ndarray,
                jac_upper: np.ndarray) -> np.ndarray:
        """Generalised forces (2, 7 dofs) for the next neural period; advances the patient's clock one tick.

        ``q`` are the arms' postures (2, 8: shoulder quaternion, hinges), ``qd`` their dof velocities,
        ``jac`` the hands' position Jacobians (2, 3, 7), ``joints`` the shoulder and elbow centres
        (2, 2, 3) and ``jac_upper`` the upper arms' rotational Jacobians (2, 3, 7). The returned array
        is reused by the next call.
        """
        patient_torques(self.tick, self.h, hands, q, qd, jac, joints, jac_upper, *self.arrays())
        self.tick += 1
        return self._tau
