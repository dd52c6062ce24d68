"""A guard that acts only near the watchdog's limit: would it remove self's held-out start-transient stop
(S9, stage 7, BilateralSelfMimic-v2, seed 2472764687) at less training cost than speed_slope_probe.py's
linear slope? Self's current per-axis oracle (self_oracle.pkl's best so far) with each arm's U_B raised by
SLOPE x max(0, speed - THRESHOLD) / (0.25 m/s - THRESHOLD), speed the arm's handle speed in the last
step's info. The held-out episode first; the 42 training episodes only for a guard that removes the stop
(--training).

    .venv/bin/python docs/results/search_v2/pilots/speed_hinge_probe.py THRESHOLD:SLOPE ... [--training]
"""
import pickle
import sys
from pathlib import Path

import numpy as np

from benchmarks import spastic_search as ss
from bilateral_env.layout import action_from_gains, gains_from_action
from engine.rollout import rollout_by_id

CHECKPOINT = Path(__file__).parents[1] / "self_oracle.pkl"
LIMIT_M_S = 0.25


class SpeedGuarded:
    """The oracle, each arm's U_B moved by slope x its handle speed's excess over the threshold."""

    privileged = True

    def __init__(self, x, threshold: float, slope: float):
        self.oracle = ss.policy_of("self", "oracle", x)
        self.threshold, self.slope, self.excess = threshold, slope, np.zeros(2)

    def observe(self, info):
        self.oracle.observe(info)
        speed = np.linalg.norm(info["velocity"], axis=1)
        self.excess = np.maximum(0.0, speed - self.threshold) / (LIMIT_M_S - self.threshold)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        u_b, u_k = gains_from_action(self.oracle.predict(obs)[0])
        u_b = np.clip(u_b + self.slope * self.excess[:, None], -1.0, 1.0)
        return action_from_gains(u_b, u_k).astype(np.float32), None


state = pickle.loads(CHECKPOINT.read_bytes())
print(f"self oracle at generation {len(state['history'])}, training best {state['best_score']:.4f}")
held_out = ss.TrainingEpisode("BilateralSelfMimic-v2", "S9", 7, 2472764687)
for guard in (a for a in sys.argv[1:] if not a.startswith("--")):
    threshold, slope = map(float, guard.split(":"))
    s9 = rollout_by_id(held_out.env_id, SpeedGuarded(state["best_x"], threshold, slope), held_out.seed,
                       subject="S9", stage=7)
    line = f"threshold {threshold:.3f} m/s slope {slope:+.2f}: S9 held-out {s9.score:.4f}, {s9.steps} steps, " \
           f"stop {s9.safety_stop}"
    if "--training" in sys.argv and s9.safety_stop is None:
        scores = [rollout_by_id(ep.env_id, SpeedGuarded(state["best_x"], threshold, slope), ep.seed,
                                subject=ep.subject, stage=ep.stage).score for ep in ss.training_episodes("self")]
        line += f"; training mean {np.mean(scores):.4f}"
    print(line, flush=True)
