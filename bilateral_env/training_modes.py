"""Paper 002's training modes and treatment programme on the UR10/UR5 system.

- **Modes** (002 section 3): *bilateral* symmetric training (BSRMT), the unaffected arm leading and the
  affected arm following in mirror image (000 eq. 7 couples the two robots), and *unilateral* training
  (URMT), the paretic arm alone: the master robot holds the unaffected hand at rest, out of the loop,
  and the slave's admittance gives partial assistance toward the task (002: "a helpful push in the
  desired direction"). 002 compares only the paretic arms, so in unilateral training the score's
  per-hand errors are the affected hand's (:func:`handle_weights`).
- **Coupling** c (002 2.3.3, teleoperation): how much of one arm's admittance motion the other arm's
  robot follows. The desired trajectories generalise 000 eq. 7: DT_master = RT + dp_m + c dp_s and
  DT_slave = RT + c dp_m + dp_s, so c = 1 is eq. 7 (one DT for both) and c = 0 leaves each arm
  independent about the reference.
- **Gravity support** s (002 2.3.4): the share of the arm's weight, beyond what the patient carries
  (configs/patient.yaml ``gravity_support``), that the system compensates: the weight on the handle is
  (1 - carried)(1 - s) of the arm's. Modelled as MuJoCo's per-body gravity compensation on the arm's
  segments, as 002's exoskeleton supports each segment (a stated assumption: the UR's handle alone
  could not give a distributed support).
- **Programme** (002 2.3.3-2.3.4, trial of 3.1.2: 12 sessions): coupling and support start full and
  fall by 10 % of full per session, so that the arms are uncoupled and the arm's whole weight is the
  patient's by the end: 1.0, 0.9, ..., 0.1, 0.0 in sessions 1-11, and 0.0 in session 12 (002 says
  "by the very last treatment"; with 12 sessions the linear 10 % steps reach zero one session early).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .intention import REST
from .protocols import Intention

MODES = ("bilateral", "unilateral")
N_SESSIONS = 12        # 002 3.1.2: twelve 90-minute sessions, twice a week for six weeks
DECAY_PER_SESSION = 0.1  # 002 2.3.3 and 2.3.4: 10 % less coupling and gravity support each treatment


def session_factor(session: int) -> float:
    """Coupling and gravity support of a session of 002's programme: 1 - 0.1 (session - 1), until 0."""
    if isinstance(session, bool) or not isinstance(session, int | np.integer) or not 1 <= session <= N_SESSIONS:
        raise ValueError(f"session must be an integer 1..{N_SESSIONS} (002's 12-session trial), got {session!r}")
    return max(0.0, round(1.0 - DECAY_PER_SESSION * (int(session) - 1), 12))


def _fraction(name: str, value: float) -> float:
    number = isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool)
    if not number or not 0.0 <= value <= 1.0:
        raise ValueError(f"{name} must be a number in [0, 1], got {value!r}")
    return float(value)


@dataclass(frozen=True)
class TrainingSetup:
    """How the two robots work together in an episode (module docstring)."""

    mode: str = "bilateral"
    coupling: float = 1.0          # c: 1 = 000 eq. 7
    gravity_support: float = 0.0   # s: the system's share of the weight the patient does not carry
    session: int | None = None     # the 002 programme's session that set c and s, if any

    @staticmethod
    def validated(mode: str, coupling: float | None, gravity_support: float | None, session: int | None,
                  has_reference: bool) -> TrainingSetup:
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        if mode == "unilateral" and not has_reference:
            raise ValueError("mode='unilateral' needs a protocol with a reference (passive, active): in the self "
                             "protocols the unaffected arm leads (000 II.C.3), which is bilateral training")
        if session is not None and (coupling is not None or gravity_support is not None):
            raise ValueError("give session (002's programme sets coupling and gravity_support) or coupling / "
                             "gravity_support, not both")
        if mode == "unilateral" and coupling is not None:
            raise ValueError("coupling applies to bilateral training; in unilateral training the master robot "
                             "holds the unaffected hand and couples nothing")
        if session is not None:
            factor = session_factor(session)
            coupling, gravity_support = factor, factor
        if mode == "unilateral":
            coupling = 0.0
        coupling = 1.0 if coupling is None else _fraction("coupling", coupling)
        support = 0.0 if gravity_support is None else _fraction("gravity_support", gravity_support)
        return TrainingSetup(mode, coupling, support, session)

    def desired(self, reference: np.ndarray, dp_master: np.ndarray, dp_slave: np.ndarray,
                rest: np.ndarray) -> np.ndarray:
        """Both robots' desired handle positions (2, 3), master's frame: the master's, the slave's before
        the mirror map. Bilateral: the coupled 000 eq. 7; unilateral: the master at ``rest``, the slave on
        RT + its own admittance."""
        if self.mode == "unilateral":
            return np.stack([rest, reference + dp_slave])
        c = self.coupling
        return np.stack([reference + dp_master + c * dp_slave, reference + c * dp_master + dp_slave])

    def handle_weights(self) -> tuple[float, float]:
        return handle_weights(self.mode)

    def intention(self, intention: Intention, rest: np.ndarray) -> Intention:
        """The patient's intention in this mode: unilateral, the unaffected hand rests at ``rest``."""
        if self.mode == "bilateral":
            return intention
        phase, effort = intention.phase.copy(), intention.effort.copy()
        phase[:, 0], effort[:, 0] = REST, 0.0
        return intention._replace(master=np.broadcast_to(rest, intention.master.shape).copy(), phase=phase,
                                  effort=effort)


def handle_weights(mode: str) -> tuple[float, float]:
    """Weights of the (master, slave) hands in the score's per-hand errors: both alike in bilateral
    training; the affected hand only in unilateral training (002 section 3 compares the paretic arms)."""
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    return (0.5, 0.5) if mode == "bilateral" else (0.0, 1.0)
