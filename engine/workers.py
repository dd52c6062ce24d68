"""Where an experiment's jobs run: in this process, a pool of spawned processes, or Ray tasks.

:class:`Workers` is held open for as many batches as a command needs (a search scores candidate after
candidate on the same warm processes) and runs each batch with :meth:`Workers.each` (results in
completion order, to a callback) or :meth:`Workers.map` (a list in the jobs' order). The same job gives
the same result wherever it runs. A job must be a module's top-level function, so that spawned
processes and Ray's nodes import it.

An interrupt (Ctrl-C) or a failed job stops the batch within a second or so: the pool's processes,
which ignore SIGINT, are killed and the temporaries of the atomic writes they were in removed under
``scratch`` (engine/atomic.py); Ray's pending tasks are cancelled (engine/scaleout.py). The exception
then propagates; the caller says what it kept.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

from engine.atomic import remove_temporaries


class Workers:
    """``workers`` processes (in-process for one worker), or Ray at ``ray`` (an address or
    engine.scaleout.LOCAL) with ``workers`` CPUs for a local Ray; a context manager."""

    def __init__(self, workers: int, ray: str | None = None, scratch: Path | None = None) -> None:
        if workers < 1:
            raise ValueError(f"workers must be at least 1, got {workers}")
        self.workers, self.ray, self.scratch = workers, ray, scratch
        self._pool: ProcessPoolExecutor | None = None
        self._stack = contextlib.ExitStack()

    def __enter__(self) -> Workers:
        if self.ray is not None:
            from engine.scaleout import ray_session

            self._stack.enter_context(ray_session(self.ray, self.workers))
        return self

    def __exit__(self, *exc_info: Any) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
        self._stack.close()

    def each(self, function: Callable[..., Any], arguments: Mapping[Any, tuple],
             on_result: Callable[[Any, Any], None]) -> None:
        """``function(*arguments[key])`` for every key; ``on_result(key, value)`` here as each finishes."""
        if self.ray is not None:
            from engine.scaleout import run_tasks

            run_tasks(function, arguments, self.ray, self.workers, on_result)
        elif self.workers == 1 or (len(arguments) <= 1 and self._pool is None):
            for key, args in arguments.items():
                on_result(key, function(*args))
        elif arguments:
            self._each_in_pool(function, arguments, on_result)

    def map(self, function: Callable[..., Any], jobs: Sequence[tuple]) -> list[Any]:
        """``[function(*job) for job in jobs]``, run where the workers are."""
        results: dict[int, Any] = {}
        self.each(function, dict(enumerate(jobs)), results.__setitem__)
        return [results[i] for i in range(len(jobs))]

    def _each_in_pool(self, function: Callable[..., Any], arguments: Mapping[Any, tuple],
                      on_result: Callable[[Any, Any], None]) -> None:
        import multiprocessing

        if self._pool is None:
            # spawn: a fresh interpreter per worker, safe with MuJoCo's and OpenMP's threads.
            self._pool = ProcessPoolExecutor(max_workers=min(self.workers, len(arguments)),
                                             mp_context=multiprocessing.get_context("spawn"))
        try:
            # submit() spawns the workers. Born while SIGINT is ignored, they ignore it for good (Python
            # keeps an inherited SIG_IGN), so a Ctrl-C, which the terminal sends to them too, reaches only
            # this process, which stops them; one pressed during these few milliseconds is lost.
            with sigint_ignored():
                futures = {self._pool.submit(function, *args): key for key, args in arguments.items()}
            for future in completed(futures):
                on_result(futures[future], future.result())
        except BaseException:
            with sigint_ignored():  # a second Ctrl-C must not cut the clean-up short and orphan a worker
                self._stop_pool()
            raise

    def _stop_pool(self) -> None:
        """Cancel the jobs not started, kill the workers (their jobs are lost; a resumable caller redoes
        them) and remove the temporaries of the writes they were in. Waiting for the running jobs instead
        would take up to a job's wall time, and ``shutdown(wait=True)`` after an interrupt can deadlock
        on the pool's queues."""
        pool, self._pool = self._pool, None
        processes = list((pool._processes or {}).values())  # what Python 3.14's terminate_workers() reads
        pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            process.terminate()
        for process in processes:
            process.join()
            if self.scratch is not None:
                remove_temporaries(self.scratch, process.pid)


POLL_S = 0.2   # how long the main thread sleeps at most between looks at the pool (and at a Ctrl-C)


def completed(futures: Iterable[Future]) -> Iterator[Future]:
    """The futures as they finish, like as_completed, but waking every POLL_S. A Ctrl-C that the kernel
    hands to another of this process's threads (the pool's manager or queue feeder, tqdm's monitor)
    leaves an untimed wait asleep: Python runs the handler in the main thread only when that thread
    wakes (tests/test_experiment.py: a SIGINT sent to a timer thread stopped the old wait 7.9 s later,
    at the jobs' end, this one in 0.05 s)."""
    pending = set(futures)
    while pending:
        done, pending = wait(pending, timeout=POLL_S, return_when=FIRST_COMPLETED)
        yield from done


def run_jobs(function: Callable[..., Any], jobs: Sequence[tuple], workers: int, ray: str | None = None) -> list[Any]:
    """One batch of jobs on fresh :class:`Workers`: ``[function(*job) for job in jobs]``."""
    with Workers(workers, ray) as pool:
        return pool.map(function, jobs)


@contextlib.contextmanager
def sigint_ignored() -> Iterator[None]:
    """SIGINT ignored inside the block; a no-op outside the main thread, where no signal is handled."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
