"""Would a handle-speed feature earn its slope on the training episodes? Self's plane oracle (generation
7, provisional_passive13_self7/) with both arms' U_B raised by SLOPE x (handle speed / 0.25 m/s, the
watchdog's limit), on the 42 training episodes and on the held-out episode it stops in (S9, stage 7,
BilateralSelfMimic-v2, seed 2472764687). A slope that costs training score is one the search would not
keep; one that is neutral there gets no pull either way.

    .venv/bin/python docs/results/search_v2/pilots/speed_slope_probe.py 0 0.5 1 2
"""
import sys
from pathlib import Path

import numpy as np

from benchmarks import spastic_search as ss
from bilateral_env.layout import action_from_gains, gains_from_action
from controllers.references import SpasticReferencesConfig, make_spastic_reference
from engine.rollout import rollout_by_id

FILE = Path(__file__).parents[1] / "provisional_passive13_self7" / "references_v2_provisional.yaml"
LIMIT_M_S = 0.25


class SpeedDamped:
    """The oracle, each arm's U_B moved by slope x its handle's speed over the limit (last step's info)."""

    privileged = True

    def __init__(self, slope: float):
        self.oracle = make_spastic_reference("oracle", "self", SpasticReferencesConfig.load(FILE))
        self.slope, self.speed = slope, np.zeros(2)

    def observe(self, info):
        self.oracle.observe(info)
        self.speed = np.linalg.norm(info["velocity"], axis=1) / LIMIT_M_S

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        u_b, u_k = gains_from_action(self.oracle.predict(obs)[0])
        u_b = np.clip(u_b + self.slope * self.speed[:, None], -1.0, 1.0)
        return action_from_gains(u_b, u_k).astype(np.float32), None


held_out = ss.TrainingEpisode("BilateralSelfMimic-v2", "S9", 7, 2472764687)
for slope in map(float, sys.argv[1:]):
    scores = [rollout_by_id(ep.env_id, SpeedDamped(slope), ep.seed, subject=ep.subject, stage=ep.stage).score
              for ep in ss.training_episodes("self")]
    s9 = rollout_by_id(held_out.env_id, SpeedDamped(slope), held_out.seed, subject="S9", stage=7)
    print(f"slope {slope:+.2f}: training mean {np.mean(scores):.4f}; S9 held-out {s9.score:.4f}, "
          f"{s9.steps} steps, stop {s9.safety_stop}", flush=True)
