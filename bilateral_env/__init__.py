"""bilateral-rehab: Gymnasium envs of paper 000's bilateral rehabilitation system.

Importing the package registers the env ids; entry points are strings, so nothing heavy (MuJoCo,
pinocchio) is imported until an env is made.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from . import trajectories
from .protocols import PROTOCOLS
from .trajectories import ExercisesConfig

ENTRY_POINT = "bilateral_env.env:BilateralRehabEnv"
CONTROL_RATE = 10.0  # Hz, paper 000's high-level loop

# id -> (protocol, exercise). The paper's first exercise is the default of each protocol; the other
# exercise is a registered variant so that each id has its exercise's length as max_episode_steps.
ENV_IDS = {
    "BilateralPassive-v0": ("passive", "flexion"),
    "BilateralPassiveAbduction-v0": ("passive", "abduction"),
    "BilateralActive-v0": ("active", "flexion"),
    "BilateralActiveAbduction-v0": ("active", "abduction"),
    "BilateralSelfMimic-v0": ("self_mimic", "square"),
    "BilateralSelfCooperative-v0": ("self_cooperative", "square"),
}


def episode_steps(exercise: str, control_rate: float = CONTROL_RATE, exercises: ExercisesConfig | None = None) -> int:
    """Number of control steps of an exercise (the registered ``max_episode_steps``)."""
    return trajectories.episode_steps(exercises or ExercisesConfig.load(), exercise, control_rate)


def _register_all() -> None:
    cfg = ExercisesConfig.load()
    for env_id, (protocol, exercise) in ENV_IDS.items():
        assert protocol in PROTOCOLS
        if env_id in registry:
            continue
        register(id=env_id, entry_point=ENTRY_POINT, max_episode_steps=episode_steps(exercise, exercises=cfg),
                 kwargs={"protocol": protocol, "exercise": exercise})


_register_all()
