"""``bilateral-bench reproduce``: paper 000's experiment in simulation, then the report beside the paper.

The fuzzy baseline runs the paper's design (000 III.B, Fig. 6): the ten subjects of Table 3, the
passive and active protocols with both exercises (flexion/extension, abduction/adduction) and the
self-mimic and self-cooperative squares, one seed each. ``--quick`` keeps every protocol and exercise
but only two subjects (S1, S5), for tests and CI. Results go to ``results/reproduce`` (the quick run's
episodes are the full run's first ones: a later full run reuses them), the report to ``<out>/report``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from benchmarks.reports.paper_values import PAPER_STAGE
from benchmarks.runner import ALL_EXERCISES, ALL_PROTOCOLS, ALL_SUBJECTS, Design
from engine.scaleout import add_ray_argument

QUICK_SUBJECTS = ("S1", "S5")
PAPER_DESIGN = Design(subjects=ALL_SUBJECTS, protocols=ALL_PROTOCOLS, exercises=ALL_EXERCISES, seeds=(0,),
                      stage=PAPER_STAGE)
QUICK_DESIGN = Design(subjects=QUICK_SUBJECTS, protocols=ALL_PROTOCOLS, exercises=ALL_EXERCISES, seeds=(0,),
                      stage=PAPER_STAGE)


def reproduce(out_dir: str | Path = "results/reproduce", quick: bool = False, workers: int = 2,
              progress: bool = True, ray: str | None = None):
    """Evaluate the fuzzy baseline on the paper's (or the quick) design and write the report; ``ray``: the
    episodes as Ray tasks (engine/scaleout.py)."""
    from benchmarks.reports.report import write_report
    from benchmarks.runner import evaluate

    out_dir = Path(out_dir)
    evaluate("fuzzy", QUICK_DESIGN if quick else PAPER_DESIGN, out_dir, workers, progress=progress, ray=ray)
    return write_report(out_dir, out_dir / "report")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--quick", action="store_true", help=f"only subjects {', '.join(QUICK_SUBJECTS)}")
    parser.add_argument("--out", default="results/reproduce", help="results folder (default results/reproduce)")
    parser.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_ray_argument(parser)


def main(args: argparse.Namespace) -> int:
    from engine.atomic import check_output_dir

    start = time.perf_counter()
    report = reproduce(check_output_dir(args.out, "--out"), args.quick, args.workers, progress=not args.no_progress,
                       ray=args.ray)
    print(f"report -> {report.markdown_path}")
    print(report.factor2.line())
    print(f"wall time {time.perf_counter() - start:.1f} s")
    return 0
