"""Scale-out on Ray: a sweep's episodes, or its training runs, as Ray tasks on a local Ray or a cluster.

    --ray            a local Ray started for the run (``--workers`` CPUs), shut down after it
    --ray ADDRESS    an existing cluster: ``auto`` on one of its nodes, ``ray://HEAD:10001`` from outside

Without ``--ray`` the local process pool runs the episodes (benchmarks/runner.py), as before. An episode
task computes and returns its result files' bytes; the driver writes them (engine/atomic.py), so the
nodes need no shared filesystem, and resuming (which episodes are missing) stays the driver's business.
Every node needs bilateral-rehab and its dependencies installed at the driver's versions (the wheel).
"""

from __future__ import annotations

import argparse
import logging
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from typing import Any

LOCAL = "local"  # --ray without an address: a Ray started for this run only
INSTALL_HINT = "Ray is not installed: pip install 'bilateral-rehab[ray]' (or pip install ray==2.61.0)"


def add_ray_argument(parser: argparse.ArgumentParser, cpus_flag: str = "--workers") -> None:
    """--ray [ADDRESS]; ``cpus_flag``: the command's option that sizes a local Ray."""
    parser.add_argument("--ray", nargs="?", const=LOCAL, default=None, metavar="ADDRESS",
                        help=f"run the tasks on Ray: a local Ray started for the run (no ADDRESS, {cpus_flag} "
                             "CPUs) or the cluster at ADDRESS ('auto' on a node, 'ray://HEAD:10001')")


def import_ray() -> Any:
    try:
        import ray
    except ImportError as exc:
        raise ImportError(INSTALL_HINT) from exc
    return ray


@contextmanager
def ray_session(address: str, num_cpus: int) -> Iterator[Any]:
    """The Ray to submit to: one already initialised in this process (left running), else a local one
    started with ``num_cpus`` CPUs, or a connection to the cluster at ``address``, shut down at the end."""
    ray = import_ray()
    if ray.is_initialized():
        yield ray
        return
    quiet = {"log_to_driver": False, "logging_level": logging.ERROR}
    if address == LOCAL:
        ray.init(address="local", num_cpus=num_cpus, include_dashboard=False, **quiet)
    else:
        ray.init(address=address, **quiet)
    try:
        yield ray
    finally:
        ray.shutdown()


def run_tasks(function: Callable[..., Any], arguments: Mapping[str, tuple], address: str, num_cpus: int,
              on_result: Callable[[str, Any], None], cpus_per_task: float = 1.0) -> None:
    """``function(*arguments[key])`` for every key as a Ray task; ``on_result(key, value)`` in the driver as
    each finishes, in completion order. ``function`` must be importable (a module's top-level function), so
    that the nodes import it rather than unpickle a copy. An interrupt or a failed task cancels the rest."""
    with ray_session(address, num_cpus) as ray:
        task = ray.remote(num_cpus=cpus_per_task)(function)
        pending = {task.remote(*args): key for key, args in arguments.items()}
        try:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    on_result(pending.pop(ref), ray.get(ref))
        except BaseException:
            for ref in pending:
                ray.cancel(ref, force=True)
            raise
