"""The one experiment engine: episode configs -> episodes (resumable, atomic) -> a store -> a frame.

A command states its design as a list of episode configs (frozen dataclasses with at least ``env_id``
and ``policy``; every field enters the key) and its :class:`Experiment`: the top-level job that runs one
episode and returns its result files, the reader that accepts a stored result or says why not, and the
row that one stored result gives the frame. :func:`run_experiment` then

1. keys every episode (engine/keys.py: its config and the files it reads), reading a store written
   under the older keys where that key still holds (:func:`keyed_episodes`);
2. runs the episodes without a valid stored result on :class:`engine.workers.Workers` (a local process
   pool or Ray), each episode's files written atomically in their order under ``out_dir``, the
   ``episodes/<key>.json`` that marks it done last; a corrupt or partial one is reported and redone;
3. returns the pandas frame of one row per episode, with ``attrs`` episodes_run and episodes_reused.

An interrupt (Ctrl-C) stops the run within a second or so and raises :class:`Interrupted`, which says
how many episodes are kept; a rerun of the same command resumes from them and gives the frame an
uninterrupted run gives.
"""

from __future__ import annotations

import dataclasses
import json
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from engine.atomic import atomic_write_bytes
from engine.keys import Digests, episode_files, episode_key, legacy_key
from engine.policies import load_policy
from engine.rollout import Policy
from engine.workers import Workers

Reader = Callable[[Path, str, Any], tuple[dict[str, Any] | None, str]]


class Interrupted(KeyboardInterrupt):
    """A run stopped by an interrupt once its workers are gone; the message says what was kept."""


@dataclass(frozen=True)
class Experiment:
    """How one command's episodes run, are read back and enter the frame."""

    job: Callable[[str, Any], dict[str, bytes]]     # top-level: (key, config) -> result files, done-mark last
    read: Reader                                     # (out_dir, key, config) -> (stored document, "") or (None, why)
    row: Callable[[str, Any, dict[str, Any]], dict[str, Any]]   # (key, config, document) -> the frame's row


# ------------------------------------------------------------------------------------- the store

def episode_json_path(out_dir: Path, key: str) -> Path:
    """The file that marks an episode done (every experiment's store has it)."""
    return Path(out_dir) / "episodes" / f"{key}.json"


def json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def document_bytes(key: str, config: Any, **fields: Any) -> bytes:
    """An episode's JSON document: its key, its config, then ``fields`` (NaN kept as JSON's NaN)."""
    return json.dumps({"hash": key, "config": dataclasses.asdict(config), **fields}, default=json_default).encode()


def store_files(out_dir: Path, files: dict[str, bytes]) -> None:
    """Write a job's result files under ``out_dir`` atomically, in their order (the done-mark last)."""
    for relative, data in files.items():
        atomic_write_bytes(Path(out_dir) / relative, data)


def run_and_store(job: Callable[[str, Any], dict[str, bytes]], out_dir: str, key: str, config: Any) -> str:
    """``job(key, config)`` and its files stored under ``out_dir``: what a pool worker does per episode."""
    store_files(Path(out_dir), job(key, config))
    return key


def read_result_json(path: Path) -> tuple[Any, str]:
    """(the parsed JSON of a result file, "") or (None, "not run" if it is absent, else why it is unreadable)."""
    if not path.is_file():
        return None, "not run"
    try:
        return json.loads(path.read_text()), ""
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        return None, f"unreadable result file ({exc})"


def read_keyed_result(path: Path, key: str, config: Any, field: str,
                      not_ours: str = "not a result file of this command") -> tuple[dict[str, Any] | None, str]:
    """(the result document at ``path``, "") if it is a mapping whose ``field`` is a mapping and whose hash
    and config are ``key``'s and ``config``'s; else (None, why not). For per-episode JSON results."""
    document, problem = read_result_json(path)
    if problem:
        return None, problem
    if not isinstance(document, dict) or not isinstance(document.get(field), dict):
        return None, not_ours
    if document.get("hash") != key or document.get("config") != dataclasses.asdict(config):
        return None, "result file belongs to another episode config"
    return document, ""


def field_reader(field: str, not_ours: str = "not a result file of this command") -> Reader:
    """The reader of a store whose episodes are one JSON document each with a mapping ``field``."""
    def read(out_dir: Path, key: str, config: Any) -> tuple[dict[str, Any] | None, str]:
        return read_keyed_result(episode_json_path(out_dir, key), key, config, field, not_ours)
    return read


# ------------------------------------------------------------------------------------- keys

def keyed_episodes(configs: Sequence[Any], out_dir: Path, read: Reader, digests: Digests) -> dict[str, Any]:
    """key -> config for the design. An episode with no file under its key whose result the store holds
    under its legacy key (engine.keys.legacy_key: every config file entered it, so it is valid exactly
    while no config file changed) keeps that key: such a store is read, not rerun."""
    files_of: dict[tuple[str, str], tuple[Path, ...]] = {}
    keyed = {}
    for config in configs:
        files = files_of.setdefault((config.env_id, config.policy), episode_files(config.env_id, config.policy))
        key = episode_key(config, digests.of(files))
        if not episode_json_path(out_dir, key).is_file():
            old = legacy_key(config, digests.folder()) if (Path(out_dir) / "episodes").is_dir() else None
            if old is not None and read(out_dir, old, config)[0] is not None:
                key = old
        keyed[key] = config
    return keyed


# ------------------------------------------------------------------------------------- running

def episodes_to_run(out_dir: Path, keyed: dict[str, Any], read: Reader, quiet: bool = False) -> dict[str, Any]:
    """The episodes of ``keyed`` whose stored result ``read(out_dir, key, config)`` does not accept; each
    one that is there but not accepted (corrupt, partial, another config) is reported on stderr unless
    ``quiet``."""
    todo = {}
    for key, config in keyed.items():
        document, problem = read(out_dir, key, config)
        if document is None:
            if problem != "not run" and not quiet:
                print(f"redoing episode {key} ({config.env_id}, {config.subject}, seed {config.seed}): {problem}",
                      file=sys.stderr)
            todo[key] = config
    return todo


def run_stored(out_dir: Path, todo: dict[str, Any], job: Callable[[str, Any], dict[str, bytes]], workers: int,
               total: int, progress: bool, ray: str | None, read: Reader) -> None:
    """``job(key, config)`` for every episode of ``todo``, its files stored under ``out_dir``, with a progress
    bar that starts at the ``total - len(todo)`` episodes already done: as Ray tasks when ``ray`` is an
    address (the driver stores), else on ``workers`` processes (each stores its own). An interrupt raises
    :class:`Interrupted` once no worker (or no Ray task) is left; the episodes it says are kept are those
    whose stored result ``read`` accepts then (a worker may have stored one the driver was not yet told of)."""
    from tqdm import tqdm

    if not todo:
        return
    with tqdm(total=total, initial=total - len(todo), desc="episodes", unit="ep", disable=not progress) as bar:
        try:
            with Workers(workers, ray, scratch=Path(out_dir)) as pool:
                if ray is not None:
                    pool.each(job, {key: (key, config) for key, config in todo.items()},
                              lambda key, files: (store_files(out_dir, files), bar.update()))
                else:
                    pool.each(run_and_store, {key: (job, str(out_dir), key, config) for key, config in todo.items()},
                              lambda key, _: bar.update())
        except KeyboardInterrupt:
            kept = total - len(episodes_to_run(out_dir, todo, read, quiet=True))
            raise Interrupted(f"{kept} of {total} episodes kept in {out_dir}; rerun the same command to "
                              "resume") from None


def run_experiment(experiment: Experiment, configs: Sequence[Any], out_dir: str | Path, workers: int = 2,
                   progress: bool = True, ray: str | None = None):
    """Run (or reuse) every episode of ``configs``; the frame of one row per episode (module docstring)."""
    import pandas as pd

    out_dir = Path(out_dir)
    digests = Digests()
    keyed = keyed_episodes(configs, out_dir, experiment.read, digests)
    todo = episodes_to_run(out_dir, keyed, experiment.read)
    run_stored(out_dir, todo, experiment.job, workers, len(keyed), progress, ray, experiment.read)
    changed = digests.changed() if todo else []
    if changed:
        print(f"warning: {', '.join(p.name for p in changed)} changed during the run; the episodes just run may "
              "mix the old and new files: rerun after the change settles", file=sys.stderr)
    rows = []
    for key, config in keyed.items():
        document, problem = experiment.read(out_dir, key, config)
        if document is None:
            raise RuntimeError(f"episode {key} ({config}) has no valid result after the run: {problem}")
        rows.append(experiment.row(key, config, document))
    frame = pd.DataFrame(rows)
    frame.attrs.update(episodes_run=len(todo), episodes_reused=len(keyed) - len(todo))
    return frame


# ------------------------------------------------------------------------------------- policies

# Per process, so that a worker loads each policy once; keyed by the model file's digest too, so that
# a model file rewritten between two evaluations in one process is loaded again.
_POLICY_CACHE: dict[tuple[str, str, str | None, str], Policy] = {}


def cached_policy(spec: str, sha256: str, family: str | None = None, patient: str = "v1") -> Policy:
    """``load_policy(spec, family, patient)``, loaded once per process. A privileged policy (the oracle) is
    not kept: it holds what it observed of an episode, and no result may depend on the episodes before."""
    key = (spec, sha256, family, patient)
    if key in _POLICY_CACHE:
        return _POLICY_CACHE[key]
    policy = load_policy(spec, family, patient)
    if not getattr(policy, "privileged", False):
        _POLICY_CACHE[key] = policy
    return policy
