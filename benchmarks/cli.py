"""``bilateral-bench``: the project's command line.

Each subcommand lives in its own module, imported only when used, which defines
``add_arguments(parser)`` and ``main(args) -> int``.
"""

from __future__ import annotations

import argparse
import importlib
import sys

SUBCOMMANDS = {
    "perf": ("benchmarks.perf", "env and fuzzy-inference speed beside the physics floor and scikit-fuzzy"),
    "perf-ray": ("benchmarks.perf_scaleout", "Ray tasks beside the local process pool on the reproduce design"),
    "evaluate": ("benchmarks.runner", "run a policy over subjects x protocols x exercises x seeds"),
    "report": ("benchmarks.report", "write the Markdown/HTML report beside paper 000's tables"),
    "reproduce": ("benchmarks.reproduce", "evaluate the fuzzy baseline on the paper's design, then report"),
    "record": ("benchmarks.record", "record an episode to a rerun .rrd file or an mp4 video"),
    "train": ("agents.train", "train a learned gain scheduler with Stable-Baselines3"),
    "train-sweep": ("agents.sweep", "configs x training seeds of train runs, one after another or on Ray"),
    "compare": ("benchmarks.compare", "compare baselines and trained agents on held-out subjects"),
    "benchmark": ("benchmarks.benchmark", "reference policies and agents on held-out patients: normalised scores"),
    "search-references": ("benchmarks.search_references", "search the best fixed gains and the oracle's table"),
    "swivel-report": ("benchmarks.swivel_report", "002's swivel-angle predictors against the simulated patient"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="bilateral-bench", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (module_name, help_text) in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(_module=module_name)
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name != module_name:
                raise
            p.set_defaults(_missing=True)
            continue
        module.add_arguments(p)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if getattr(args, "_missing", False):
        print(f"bilateral-bench {args.command}: not available in this version ({args._module} missing)",
              file=sys.stderr)
        return 2
    return int(importlib.import_module(args._module).main(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
