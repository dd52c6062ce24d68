"""An optimistic bound on what a state-dependent schedule can gain over constants (issue 20).

Each constant of a one-parameter family of actions runs the family's training episodes of
``--subjects`` (benchmarks/spastic_search.py's: stages 5-7 x seeds 1000-1001, the two env ids
alternating); each step is put in the bucket of the affected arm's state under the middle constant
(reflex, spasm, end range above 0.1; slacking: drive below 0.9), and each bucket is given the constant
that collects the most reward there. The sum of those bests against the best constant bounds a
schedule on these states from above, dynamics between buckets ignored (a switch costs nothing here).

    python scripts/state_headroom.py --family self --subjects S2 S5
    python scripts/state_headroom.py --family passive --subjects S2 S5
    python scripts/state_headroom.py --family self --subjects S2 S5 --by-stage   # a schedule that knows the stage

The constants: self, the master at U_B = -1 (the least lag behind the unaffected hand) and the slave's
U_B in LEVELS (K has no effect), or with ``--arm master`` the slave at 0 and the master's U_B in LEVELS;
passive and active, U_B = U_K = U on both arms and axes.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict

import gymnasium as gym
import numpy as np

import bilateral_env  # noqa: F401  (registers the ids)
from benchmarks.spastic_search import training_episodes
from bilateral_env.layout import action_from_gains

LEVELS = (-1.0, -0.5, 0.0, 0.5, 1.0)
STATES = ("reflex", "spasm", "end_range", "slack")


def constant_action(family: str, level: float, arm: str = "slave") -> np.ndarray:
    if family == "self":   # the other arm where the constants found it best (master -1, slave 0)
        pair = (-1.0, level) if arm == "slave" else (level, 0.0)
        b, k = np.array([[pair[0]] * 3, [pair[1]] * 3]), np.zeros((2, 3))
    else:
        b = k = np.full((2, 3), level)
    return action_from_gains(b, k).astype(np.float32)


def affected_state(info) -> tuple[bool, ...]:
    return (info["reflex"][1] > 0.1, info["spasm"][1] > 0.1, info["end_range"][1] > 0.1, info["drive"][1] < 0.9)


def run(episode, action, patient: dict | None = None) -> tuple[np.ndarray, list[tuple[bool, ...]], object]:
    kwargs = {"patient": patient} if patient else {}
    env = gym.make(episode.env_id, subject=episode.subject, stage=episode.stage, **kwargs)
    env.reset(seed=episode.seed)
    rewards, states = [], []
    while True:
        _, reward, terminated, truncated, info = env.step(action)
        rewards.append(reward)
        states.append(affected_state(info))
        if terminated or truncated:
            return np.asarray(rewards), states, info.get("safety_stop")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--family", choices=("passive", "active", "self"), required=True)
    parser.add_argument("--subjects", nargs="+", default=["S2", "S5"])
    parser.add_argument("--arm", choices=("master", "slave"), default="slave",
                        help="self: the arm whose U_B varies (the other held at master -1 / slave 0)")
    parser.add_argument("--patient", type=json.loads, default=None,
                        help="the env's patient overrides as JSON (as scripts/headroom_pilot.py takes them)")
    parser.add_argument("--by-stage", action="store_true",
                        help="bucket by (stage, state): a schedule that also knows the Brunnstrom stage")
    args = parser.parse_args()
    episodes = [e for e in training_episodes(args.family) if e.subject in args.subjects]
    totals = dict.fromkeys(LEVELS, 0.0)
    buckets: dict[tuple, dict[float, float]] = defaultdict(lambda: dict.fromkeys(LEVELS, 0.0))
    counts: dict[tuple, int] = defaultdict(int)
    stage_totals: dict[int, dict[float, float]] = defaultdict(lambda: dict.fromkeys(LEVELS, 0.0))
    for episode in episodes:
        runs = {level: run(episode, constant_action(args.family, level, args.arm), args.patient) for level in LEVELS}
        for level, (rewards, _, stop) in runs.items():
            totals[level] += rewards.sum()
            stage_totals[episode.stage][level] += rewards.sum()
            if stop:
                print(f"{episode.subject} stage {episode.stage} seed {episode.seed} U {level:+g}: stopped, {stop}")
        n = max(len(r[0]) for r in runs.values())
        # a stopped run's stop cost is in its last reward; it collects nothing after it
        padded = {level: np.pad(r[0], (0, n - len(r[0]))) for level, r in runs.items()}
        states = runs[0.0][1] + [runs[0.0][1][-1]] * (n - len(runs[0.0][1]))
        if args.by_stage:
            states = [(episode.stage, *state) for state in states]
        for k in range(n):
            counts[states[k]] += 1
            for level in LEVELS:
                buckets[states[k]][level] += padded[level][k]
    per_episode = len(episodes)
    print(f"{args.family}: {per_episode} training episodes, patient overrides {args.patient}; mean score per constant:",
          ", ".join(f"U {level:+g}: {v / per_episode:.4f}" for level, v in totals.items()))
    for stage, sums in sorted(stage_totals.items()):
        best = max(sums, key=sums.get)
        print(f"stage {stage}: the best constant U {best:+g}: {sums[best] / per_episode:.4f} "
              f"(U 0: {sums[0.0] / per_episode:.4f})")
    print(f"stage-wise best {sum(max(s.values()) for s in stage_totals.values()) / per_episode:.4f}")
    print("bucket (" + ("stage, " if args.by_stage else "") + ", ".join(STATES)
          + "): steps, the best constant there and its sum / episode")
    bound = 0.0
    for state, sums in sorted(buckets.items(), key=lambda item: -counts[item[0]]):
        best = max(sums, key=sums.get)
        bound += sums[best] / per_episode
        print(f"{tuple(int(s) for s in state)}: {counts[state]} steps, U {best:+g}: {sums[best] / per_episode:.4f} "
              f"(U 0: {sums[0.0] / per_episode:.4f})")
    print(f"bucket-wise best {bound:.4f} against the best constant {max(totals.values()) / per_episode:.4f}")


if __name__ == "__main__":
    main()
