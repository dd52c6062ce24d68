"""Paper 000's fuzzy adaptive admittance (II.B, Table 1) adapted to paper 004's joint space (iPAM).

One Table 1 rule base per rotation (theta3-theta6), from the joint force qF of 004 eq. 6 (the env's
observation) and its rate to U in [-1, 1], as 000 infers U from the handle force. The shoulder
translations d1, d2 keep Table IV's high assistance, as all of 004's test cases keep them (Table IV
varies the rotations' assistance; softening d1, d2 under the shoulder's 100 N loads moves the demand
faster than the watchdog's speed limit: a soft stop within 0.5 s, measured). U moves eq. 5's
stiffness between Table IV's two assistance levels, geometrically about their middle:
k = k_high A with A = 0.1^((1 - U) / 2), so U = +1 is "high" (A = 1), U = -1 is "low" (A = 0.1, 10 %
of the high stiffness) and U = 0 their geometric mean; the damping stays at Table IV's value (004: the
damping is constant). A growing push (U < 0) lowers the assistance so that the arm may lead; a release
(U > 0) raises it back toward the recorded movement. The input ranges are ipam.yaml ``fuzzy`` (stated
assumptions, like configs/fuzzy.yaml's for the handles).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bilateral_env.ipam.arm_model import PRISMATIC
from bilateral_env.ipam.control import LOW_ASSISTANCE
from bilateral_env.ipam.env import ACTION_SIZE, OBS_SIZE, obs_slice, table_iv_action
from bilateral_env.ipam.physics import IpamConfig, default_config
from controllers.fuzzy import FuzzyConfig, FuzzyInference, push_inputs

PHASE_INDEX = OBS_SIZE - 1     # t / T: 0 at an episode's first observation
TRANSLATIONS = np.asarray(PRISMATIC)   # d1, d2: kept at Table IV's high assistance


class JointFuzzyScheduler:
    """SB3-style policy for the iPAM envs (module docstring). It differentiates the joint force between
    successive observations of one episode (the env observes no rate), restarting at t / T = 0."""

    def __init__(self, config: IpamConfig | None = None, fuzzy: FuzzyConfig | None = None) -> None:
        self.config = config or default_config()
        self.inference = FuzzyInference(FuzzyConfig.load() if fuzzy is None else fuzzy)
        self.ranges = self.config.fuzzy
        self.step_s = 1.0 / self.config.control.scheduler_rate
        high = table_iv_action(self.config, 1)
        self.u_damping = high[:ACTION_SIZE // 2].astype(np.float64)   # Table IV's constant damping
        low = np.where(TRANSLATIONS, 1.0, LOW_ASSISTANCE)   # d1, d2 have no low level (Table IV's key)
        low_u = self.config.assistance.actions(*self.config.assistance.table_iv(low))[1]
        self.u_low, self.u_high = low_u, high[ACTION_SIZE // 2:].astype(np.float64)
        self._last_force: np.ndarray | None = None

    def stiffness_u(self, u: np.ndarray) -> np.ndarray:
        """The action's stiffness coordinate for U (k geometric in U, like the action's own map)."""
        return self.u_low + (self.u_high - self.u_low) * (np.asarray(u) + 1.0) / 2.0

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        obs = np.asarray(obs, dtype=np.float64)
        if obs.shape != (OBS_SIZE,):
            raise ValueError(f"JointFuzzyScheduler takes one iPAM observation of shape ({OBS_SIZE},), got {obs.shape}")
        force = obs[obs_slice("joint_force")]
        first = obs[PHASE_INDEX] == 0.0 or self._last_force is None or bool(np.any(episode_start))
        rate = np.zeros_like(force) if first else (force - self._last_force) / self.step_s
        self._last_force = force.copy()
        e, ec = push_inputs(force, rate, np.asarray(self.ranges.force_range), np.asarray(self.ranges.force_rate_range))
        u = np.clip(self.inference.infer(e, ec), -1.0, 1.0)   # Table 1's output universe is [-1, 1]
        u[TRANSLATIONS] = 1.0
        return np.concatenate([self.u_damping, self.stiffness_u(u)]).astype(np.float32), state
