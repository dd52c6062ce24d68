"""``bilateral-bench``: the project's command line.

Each subcommand lives in its own module, imported only when used, which defines
``add_arguments(parser)`` and ``main(args) -> int``.

Expected errors of the user's input (:class:`bilateral_env.config.UserError`, which the config and
design errors are, and the OSErrors of a bad path) end the command here with one line,
``bilateral-bench <command>: error: <message>``, and exit code 2, argparse's for a bad command line; an
interrupt (Ctrl-C) with one line and exit code 130 (128 + SIGINT). Anything else is a bug, with its
traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from bilateral_env.config import UserError

EXIT_USER_ERROR = 2
EXIT_INTERRUPTED = 130
# The OSErrors that a wrong path given by the user raises; any other OSError keeps its traceback.
PATH_ERRORS = (FileNotFoundError, FileExistsError, NotADirectoryError, IsADirectoryError, PermissionError)
SUBCOMMANDS = {
    "perf": ("benchmarks.perf.speed", "env and fuzzy-inference speed beside the physics floor and scikit-fuzzy"),
    "perf-ray": ("benchmarks.perf.scaleout", "Ray tasks beside the local process pool on the reproduce design"),
    "evaluate": ("benchmarks.runner", "run a policy over subjects x protocols x exercises x seeds"),
    "report": ("benchmarks.reports.report", "write the Markdown/HTML report beside paper 000's tables"),
    "reproduce": ("benchmarks.reproduce", "evaluate the fuzzy baseline on the paper's design, then report"),
    "record": ("benchmarks.recording", "record an episode to a rerun .rrd file or an mp4 video"),
    "train": ("agents.train", "train a learned gain scheduler with Stable-Baselines3"),
    "probe": ("agents.probe", "how well observation history predicts the oracle's state (learnability)"),
    "distill": ("agents.distill", "distil the privileged oracle into an observation-only student (DAgger)"),
    "train-sweep": ("agents.sweep", "configs x training seeds of train runs, one after another or on Ray"),
    "training-modes": ("benchmarks.reports.training_report",
                       "002's unilateral vs bilateral training and 12-session programme"),
    "compare": ("benchmarks.compare", "compare baselines and trained agents on held-out subjects"),
    "benchmark": ("benchmarks.benchmark", "reference policies and agents on held-out patients: normalised scores"),
    "shift": ("benchmarks.shift", "learned schedulers beside fuzzy under distribution shift: scores and stops"),
    "search-references": ("benchmarks.search_references", "search the best fixed gains and the oracle's table"),
    "check-best-fixed": ("benchmarks.best_fixed_check", "do constant actions near the searched best_fixed beat it?"),
    "ipam-report": ("benchmarks.reports.ipam_report", "paper 004's Table IV cases: cyclograms, tracking errors"),
    "records": ("benchmarks.ipam_records", "paper 004's patient records (SQLite): list, show, replay, add"),
    "swivel-report": ("benchmarks.reports.swivel_report",
                      "002's swivel-angle predictors against the simulated patient"),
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
    prog = "bilateral-bench"
    try:  # the parser imports every subcommand's module: a Ctrl-C there is an interrupt too
        args = build_parser().parse_args(argv)
        prog = f"bilateral-bench {args.command}"
        if getattr(args, "_missing", False):
            print(f"{prog}: not available in this version ({args._module} missing)", file=sys.stderr)
            return EXIT_USER_ERROR
        return int(importlib.import_module(args._module).main(args) or 0)
    except (UserError, *PATH_ERRORS) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt as exc:  # its message, where a command gives one, says what was kept
        print(f"{prog}: interrupted" + (f": {exc}" if str(exc) else ""), file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
