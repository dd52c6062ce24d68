"""``bilateral-bench perf-ray``: Ray tasks beside the local process pool on the same episode grid.

    bilateral-bench perf-ray [--quick] [--repeats 2] [--workers 2] [--json FILE]

Each repeat evaluates the fuzzy baseline on the reproduce design (``--quick``: its two subjects) twice,
into fresh folders: once in the process pool and once as Ray tasks on a local Ray started for the run,
the order alternating between repeats so that machine noise hits both alike. Each timing is the
whole ``evaluate`` call, the pool's worker spawn and Ray's start-up and shutdown included, as a user
meets them; beside it the Ray run without its start-up and shutdown (a fixed cost of a few seconds that
a long sweep amortises). Reported: the medians of episodes/s and of the per-repeat ratios Ray / pool
(issue 13: at least 0.9), and whether the two runs' episodes.csv rows are equal in every column but
``wall_s``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.reproduce import PAPER_DESIGN, QUICK_DESIGN
from benchmarks.runner import Design, evaluate
from engine.atomic import atomic_write_bytes, check_output_file
from engine.scaleout import LOCAL, add_ray_argument, ray_session

MEASURED_ONLY = ["wall_s"]  # a wall-clock time: the one column two runs of the same episode may differ in


def timed_evaluate(design: Design, out_dir: Path, workers: int, ray: str | None) -> tuple[float, float, object]:
    """(whole wall time, wall time of the episodes alone, the frame): for Ray the second leaves out its
    start-up and shutdown (ray_session around the call), for the pool it is the whole call."""
    start = time.perf_counter()
    if ray is None:
        frame = evaluate("fuzzy", design, out_dir, workers, progress=False)
        wall = time.perf_counter() - start
        return wall, wall, frame
    with ray_session(ray, workers):
        started = time.perf_counter()
        frame = evaluate("fuzzy", design, out_dir, workers, progress=False, ray=ray)
        episodes_s = time.perf_counter() - started
    return time.perf_counter() - start, episodes_s, frame


def same_rows(a, b) -> bool:
    """Equal episodes: the same rows, value for value, in every column but the measured wall time."""
    return a.drop(columns=MEASURED_ONLY).equals(b.drop(columns=MEASURED_ONLY))


def measure(design: Design, repeats: int, workers: int, ray: str) -> dict:
    pool_s, ray_s, ray_episodes_s, identical, n = [], [], [], True, 0
    for repeat in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            order = ("pool", "ray") if repeat % 2 == 0 else ("ray", "pool")
            runs = {}
            for engine in order:
                runs[engine] = timed_evaluate(design, Path(tmp) / engine, workers, ray if engine == "ray" else None)
            pool_s.append(runs["pool"][0])
            ray_s.append(runs["ray"][0])
            ray_episodes_s.append(runs["ray"][1])
            identical &= same_rows(runs["pool"][2], runs["ray"][2])
            n = len(runs["pool"][2])
            print(f"repeat {repeat}: pool {n / pool_s[-1]:.3f} ep/s, ray {n / ray_s[-1]:.3f} ep/s "
                  f"({n / ray_episodes_s[-1]:.3f} without its start-up and shutdown)", file=sys.stderr)
    return {"episodes": n, "workers": workers, "repeats": repeats,
            "pool_episodes_per_s": n / statistics.median(pool_s), "ray_episodes_per_s": n / statistics.median(ray_s),
            "ratio_ray_over_pool": statistics.median(p / r for p, r in zip(pool_s, ray_s)),
            "ratio_ray_episodes_over_pool": statistics.median(p / r for p, r in zip(pool_s, ray_episodes_s)),
            "ray_start_and_shutdown_s": statistics.median(r - e for r, e in zip(ray_s, ray_episodes_s)),
            "pool_wall_s": pool_s, "ray_wall_s": ray_s, "ray_episodes_wall_s": ray_episodes_s,
            "rows_identical": identical}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--quick", action="store_true", help="the quick reproduce design (2 subjects)")
    parser.add_argument("--repeats", type=int, default=2, help="repeats, alternating the order (default 2)")
    parser.add_argument("--workers", type=int, default=2, help="pool processes and Ray CPUs (default 2)")
    parser.add_argument("--json", type=Path, default=None, help="also write the figures to this JSON file")
    add_ray_argument(parser)


def main(args: argparse.Namespace) -> int:
    if args.repeats < 1 or args.workers < 1:
        print("bilateral-bench perf-ray: error: --repeats and --workers must be at least 1", file=sys.stderr)
        return 2
    if args.json is not None:
        check_output_file(args.json, "--json")
    result = measure(QUICK_DESIGN if args.quick else PAPER_DESIGN, args.repeats, args.workers, args.ray or LOCAL)
    print(f"{result['episodes']} episodes x {result['repeats']} repeats, {result['workers']} workers: "
          f"pool {result['pool_episodes_per_s']:.3f} ep/s, Ray {result['ray_episodes_per_s']:.3f} ep/s, "
          f"Ray / pool {result['ratio_ray_over_pool']:.3f} (median of repeats; "
          f"{result['ratio_ray_episodes_over_pool']:.3f} without Ray's start-up and shutdown, "
          f"{result['ray_start_and_shutdown_s']:.1f} s); "
          f"episodes.csv rows identical: {result['rows_identical']}")
    if args.json is not None:
        atomic_write_bytes(args.json, (json.dumps(result, indent=2) + "\n").encode())
    return 0
