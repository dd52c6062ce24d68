"""The cost of recording: full episodes with and without ``RerunRecorder``, interleaved.

Issue 6's target: recording at the 10 Hz loop adds at most 30 % to an episode's wall time. Each pair
runs one whole BilateralActive-v0 episode under the fuzzy scheduler bare, then the same episode
recorded to an .rrd file in a temporary folder, each timed up to the end of ``close`` (which sends
what the recorder still holds); medians over the pairs and their ratio.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

ENV_ID = "BilateralActive-v0"


def _episode_seconds(env, policy, seed: int) -> float:
    """Wall time of one whole episode and the env's close (where a recorder sends what it holds)."""
    from engine.rollout import rollout

    start = time.perf_counter()
    rollout(env, policy, seed)
    env.close()
    return time.perf_counter() - start


def run_recording_perf(pairs: int = 5) -> dict:
    import gymnasium as gym

    import bilateral_env  # noqa: F401
    from bilateral_env.recording import RerunRecorder
    from engine.policies import load_policy

    policy = load_policy("fuzzy")
    bare_s, recorded_s = [], []
    with tempfile.TemporaryDirectory() as folder:
        for k in range(pairs):
            bare_s.append(_episode_seconds(gym.make(ENV_ID), policy, seed=k))
            recorded = RerunRecorder(gym.make(ENV_ID), path=Path(folder) / f"episode{k}.rrd")
            recorded_s.append(_episode_seconds(recorded, policy, seed=k))
    bare_median, recorded_median = statistics.median(bare_s), statistics.median(recorded_s)
    return {"env_id": ENV_ID, "pairs": pairs, "bare_s": bare_s, "recorded_s": recorded_s,
            "bare_median_s": bare_median, "recorded_median_s": recorded_median,
            "overhead": recorded_median / bare_median - 1.0}


def format_recording_perf(r: dict) -> str:
    verdict = "met" if r["overhead"] <= 0.30 else "MISSED"
    return (f"recording ({r['env_id']}, fuzzy, {r['pairs']} interleaved pairs of full episodes): bare "
            f"{r['bare_median_s']:.2f} s, with RerunRecorder {r['recorded_median_s']:.2f} s (medians): "
            f"+{100 * r['overhead']:.0f} % (target <= 30 %: {verdict})")
