"""The patient model is stable for every value its config accepts (issue 11): episodes at the bounds.

The bound of the stretch reflex's gain (configs/patient.yaml) sits below the limit measured by
scripts/stability_limits.py; here the patient runs at the bound, the reflex at its most sensitive
threshold, held by the nominal and the stiffest robot, without a protective stop. (The lowest damping
of the action range is another matter: with a stiff-armed patient the coupled loop of the hand's
delayed impedance and a limp admittance can oscillate, which the watchdog stops; README, assumptions.)
"""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

from bilateral_env.config import ConfigError
from bilateral_env.patient import ArmProfile

SPASTICITY_BOUND = dataclasses.fields(ArmProfile)[[f.name for f in dataclasses.fields(ArmProfile)]
                                                  .index("spasticity_gain")].metadata["hi"]


@pytest.mark.parametrize("env_id", ["BilateralPassive-v1", "BilateralActive-v1", "BilateralSelfMimic-v1"])
@pytest.mark.parametrize("u", [0.0, 1.0])
def test_the_strongest_accepted_spasticity_does_not_self_oscillate(env_id, u):
    env = gym.make(env_id, stage=5, patient={"stages": {5: {"spasticity_gain": SPASTICITY_BOUND,
                                                            "spasticity_threshold": 0.0}}})
    env.reset(seed=0)
    action = np.full(env.action_space.shape, u, np.float32)
    for _ in range(100):
        _, _, terminated, _, info = env.step(action)
        assert not terminated, info["safety_stop"]
    assert np.abs(env.unwrapped.data.qvel).max() < 20.0   # rad/s: no runaway joint


def test_a_spasticity_beyond_the_bound_is_refused():
    with pytest.raises(ConfigError, match="spasticity_gain"):
        gym.make("BilateralActive-v1", patient={"stages": {5: {"spasticity_gain": SPASTICITY_BOUND + 0.5}}})
