"""rl-zoo3 on the benchmark's training population: the Gymnasium ids its ``--gym-packages`` imports.

    python -m rl_zoo3.train --algo ppo --env BilateralActivePopulation-v1 --gym-packages agents.zoo \\
        --conf-file agents/rl_zoo_ppo.yaml --vec-env subproc --num-threads 1 --seed 0 --eval-freq -1

rl-zoo3 makes its envs by id; the project's training env is no single id but a population
(:class:`agents.population.PopulationEnv`: a new patient of S1-S7 x stages 5-7 every episode). Importing
this module registers one id per agent config of :data:`POPULATION_IDS`, each the config's population
over its env ids, so that rl-zoo3 trains on what ``bilateral-bench train`` trains on.
``agents/rl_zoo_ppo.yaml`` (:data:`HYPERPARAMETER_FILE`) holds the config's PPO set-up in rl-zoo3's
format. The trained ``<env>.zip`` with its ``<env>/vecnormalize.pkl`` loads in ``evaluate``,
``benchmark`` and ``record`` as a plain SB3 zip (engine/agent_file.py).
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym

HYPERPARAMETER_FILE = Path(__file__).with_name("rl_zoo_ppo.yaml")
# id -> agents/configs file: the v1 benchmark's active baseline, and each family's on the spastic patient (v2)
POPULATION_IDS = {"BilateralActivePopulation-v1": "baseline_active_ppo.yaml",
                  **{f"Bilateral{family.capitalize()}Population-v2": f"baseline_{family}_ppo_v2.yaml"
                     for family in ("active", "passive", "self")}}


def population_env(config: str) -> gym.Env:
    """The training population of agent config ``config`` (a bare name of configs/agents/ or a path)."""
    from .config import AgentConfig
    from .population import PopulationEnv

    agent = AgentConfig.load(config)
    return PopulationEnv(agent.env_ids, agent.population)


for _env_id, _config in POPULATION_IDS.items():
    if _env_id not in gym.registry:
        gym.register(_env_id, entry_point="agents.zoo:population_env", kwargs={"config": _config})
