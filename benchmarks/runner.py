"""``bilateral-bench evaluate``: run a policy over subjects x protocols x exercises x seeds.

A thin command over the experiment engine (engine/experiment.py): every episode is keyed by its config
and the files it reads (engine/keys.py), so that a changed config file never reuses a result computed
with the old one and an unrelated one re-keys nothing. Per episode the run writes

    <out>/episodes/<key>.json   config, metrics (the env's score, engine.rollout.episode_scores, and the
                                measures of bilateral_env.metrics.episode_metrics), series digest
    <out>/series/<key>.npz      the time series (benchmarks.episodes.SERIES_KEYS), compressed

each atomically (engine/atomic.py), the npz first and the JSON last, so a JSON file is
the mark of a finished episode. A rerun skips the episodes whose files are valid; a corrupt or partial
one (unparsable, another key or config, missing or altered npz) is reported and redone. At the end
``episodes.csv`` (and ``episodes.parquet`` when pyarrow is importable) is rebuilt from the per-episode
files of the design: one row per episode, its config columns first, then every metric.

Bad input (an unknown policy, a missing or unloadable model, a subject not in configs/subjects.yaml,
an unknown protocol or exercise) raises :class:`BadInputError` before any episode runs; the command
line checks its --out folder first (engine.atomic.check_output_dir).

An interrupt (Ctrl-C, SIGINT) stops the run within a second or so: the workers, which ignore SIGINT, are
killed, the temporaries of the writes they were in are removed (engine/atomic.py), and
engine.experiment.Interrupted says how many episodes are kept; a rerun of the same command resumes from them.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import io
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks import episodes
from bilateral_env import BEHAVIOUR_OF_VERSION, BRUNNSTROM_STAGES, ENV_IDS, FAMILY_OF_PROTOCOL, PATIENT_IDS
from bilateral_env.config import UserError
from bilateral_env.protocols import PROTOCOLS
from controllers import registry
from engine.atomic import atomic_write_bytes, check_output_dir
from engine.experiment import (
    Experiment,
    cached_policy,
    document_bytes,
    episode_json_path,
    read_keyed_result,
    run_experiment,
)
from engine.keys import file_sha256, model_sha256
from engine.policies import FAMILY_REFERENCES, load_policy
from engine.scaleout import add_ray_argument

ALL_SUBJECTS = tuple(f"S{i}" for i in range(1, 11))  # paper 000 Table 3
ALL_PROTOCOLS = tuple(PROTOCOLS)
ALL_EXERCISES = tuple(dict.fromkeys(exercise for _, exercise in ENV_IDS.values()))
MASTERS = ("ur10", "ur5")
ENV_ID_OF = {combo: env_id for env_id, combo in ENV_IDS.items()}  # (protocol, exercise) -> env id


def policy_family(policy_spec: str, protocol: str) -> str | None:
    """The family a policy is loaded for in a protocol's episodes (bilateral_env.FAMILY_OF_PROTOCOL): only
    the per-family references have one; derived, so the family is no field of an episode's config."""
    return FAMILY_OF_PROTOCOL[protocol] if policy_spec in FAMILY_REFERENCES else None


class BadInputError(UserError, ValueError):
    """The evaluation's input is wrong; the message names what. Raised before any episode runs."""


# ------------------------------------------------------------------------------------- the design

@dataclass(frozen=True)
class Design:
    """What to run: every (protocol, exercise) of ENV_IDS in the selection, for each subject and seed."""

    subjects: tuple[str, ...] = ALL_SUBJECTS
    protocols: tuple[str, ...] = ALL_PROTOCOLS
    exercises: tuple[str, ...] = ALL_EXERCISES
    seeds: tuple[int, ...] = (0,)
    stage: int | None = None  # None: each protocol's own stage (000 Table 2)
    master: str = "ur10"
    patient: str = "v0"       # the env ids' patient version (BEHAVIOUR_OF_VERSION): v0 the paper's

    def combos(self) -> list[tuple[str, str]]:
        """The (protocol, exercise) pairs of the design, in ENV_IDS order."""
        return [combo for combo in ENV_IDS.values()
                if combo[0] in self.protocols and combo[1] in self.exercises]

    def env_id(self, combo: tuple[str, str]) -> str:
        """The registered id of a (protocol, exercise) pair on the design's patient."""
        return next(env_id for env_id, pair in PATIENT_IDS[self.patient].items() if pair == combo)


@dataclass(frozen=True)
class EpisodeConfig:
    """Everything that determines one episode's result (the files it reads enter its key separately)."""

    policy: str
    policy_sha256: str  # of the model file; "" for a baseline (its parameters are in configs/)
    env_id: str
    protocol: str
    exercise: str
    subject: str
    stage: int
    master: str
    seed: int

    def env_kwargs(self) -> dict[str, Any]:
        return {"subject": self.subject, "stage": self.stage, "master": self.master}


CONFIG_COLUMNS = ("hash", *(f.name for f in dataclasses.fields(EpisodeConfig)))
TEXT_CONFIG_COLUMNS = [c for c in CONFIG_COLUMNS if c not in ("stage", "seed")]  # a hash may look numeric


def validate_design(design: Design) -> None:
    """BadInputError naming the first thing in ``design`` that is not known."""
    from bilateral_env.anthropometry import SubjectsConfig

    known_subjects = SubjectsConfig.load().subjects
    _check_members("subject", design.subjects, known_subjects, "configs/subjects.yaml")
    _check_members("protocol", design.protocols, ALL_PROTOCOLS, "the protocols")
    _check_members("exercise", design.exercises, ALL_EXERCISES, "the exercises")
    if design.stage is not None and design.stage not in BRUNNSTROM_STAGES:
        raise BadInputError(f"stage must be a Brunnstrom stage {BRUNNSTROM_STAGES} (000 Table 2), got {design.stage!r}")
    if design.patient not in BEHAVIOUR_OF_VERSION:
        raise BadInputError(f"patient must be one of {sorted(BEHAVIOUR_OF_VERSION)}, got {design.patient!r}")
    if design.master not in MASTERS:
        raise BadInputError(f"master must be one of {MASTERS}, got {design.master!r}")
    bad_seeds = [s for s in design.seeds if isinstance(s, bool) or not isinstance(s, int) or s < 0]
    if not design.seeds or bad_seeds or len(set(design.seeds)) != len(design.seeds):
        raise BadInputError(f"seeds must be distinct non-negative integers, got {list(design.seeds)}")
    if not design.combos():
        offered = {p: PROTOCOLS[p].exercises for p in design.protocols}
        raise BadInputError(f"no episode in the design: exercises {list(design.exercises)} are not part of "
                            f"protocols {offered}")


def _check_members(kind: str, values: Sequence[str], known: Iterable[str], where: str) -> None:
    known = list(known)
    if not values:
        raise BadInputError(f"no {kind} given")
    unknown = [v for v in values if v not in known]
    if unknown:
        raise BadInputError(f"unknown {kind}(s) {unknown}: not in {where}; valid are {known}")


def episode_configs(policy_spec: str, design: Design) -> list[EpisodeConfig]:
    """The design's episodes, subject-major; each protocol's default stage unless the design sets one."""
    digest = model_sha256(policy_spec)
    return [EpisodeConfig(policy_spec, digest, design.env_id((protocol, exercise)), protocol, exercise, subject,
                          _stage(design, protocol), design.master, seed)
            for subject in design.subjects for protocol, exercise in design.combos() for seed in design.seeds]


def _stage(design: Design, protocol: str) -> int:
    return PROTOCOLS[protocol].default_stage if design.stage is None else design.stage


# ------------------------------------------------------------------------------------- storage

def series_path(out_dir: Path, key: str) -> Path:
    return Path(out_dir) / "series" / f"{key}.npz"


def series_bytes(series: dict[str, np.ndarray]) -> bytes:
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **series)
    return buffer.getvalue()


def load_series(out_dir: str | Path, key: str) -> dict[str, np.ndarray]:
    """An episode's time series (benchmarks.episodes.SERIES_KEYS; no ``reference`` in the self protocols)."""
    with np.load(series_path(Path(out_dir), key)) as npz:
        return {name: npz[name] for name in npz.files}


def evaluation_files(key: str, config: EpisodeConfig, metrics: dict[str, Any], series: dict[str, np.ndarray],
                     wall_s: float) -> dict[str, bytes]:
    """An episode's result files (path relative to the results folder -> bytes): the series, then the JSON
    that marks the episode done (NaN kept as JSON's NaN extension), in the order they are to be written."""
    npz = series_bytes(series)
    document = document_bytes(key, config, metrics=metrics, series_sha256=hashlib.sha256(npz).hexdigest(),
                              wall_s=wall_s)
    return {f"series/{key}.npz": npz, f"episodes/{key}.json": document}


def read_stored_episode(out_dir: Path, key: str, config: EpisodeConfig) -> tuple[dict[str, Any] | None, str]:
    """(the stored episode document, "") if its files are complete and match; else (None, why not)."""
    document, problem = read_keyed_result(episode_json_path(out_dir, key), key, config, "metrics",
                                          "result file is not an episode result")
    problem = problem or _series_problem(document, series_path(out_dir, key))
    return (None, problem) if problem else (document, "")


def _series_problem(document: dict[str, Any], npz_path: Path) -> str:
    if not npz_path.is_file():
        return "series file is missing"
    if file_sha256(npz_path) != document.get("series_sha256"):
        return "series file does not match its result (partial or altered)"
    return ""


def result_row(key: str, config: EpisodeConfig, document: dict[str, Any]) -> dict[str, Any]:
    """One tidy row: the hash and the episode config, then every metric and the wall time."""
    return {"hash": key, **dataclasses.asdict(config), **document["metrics"], "wall_s": document["wall_s"]}


def results_frame(frame):
    """The frame with its config columns first."""
    return frame[list(CONFIG_COLUMNS) + [c for c in frame.columns if c not in CONFIG_COLUMNS]]


def write_tables(frame, out_dir: Path) -> None:
    """episodes.csv, and episodes.parquet when pyarrow is importable, each written atomically."""
    atomic_write_bytes(out_dir / "episodes.csv", frame.to_csv(index=False).encode())
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return
    buffer = io.BytesIO()
    frame.to_parquet(buffer, index=False)
    atomic_write_bytes(out_dir / "episodes.parquet", buffer.getvalue())


def load_results(results_dir: str | Path):
    """The tidy per-episode table written by :func:`evaluate` (Parquet if present, else CSV)."""
    import pandas as pd

    results_dir = Path(results_dir)
    if (results_dir / "episodes.parquet").is_file():
        return pd.read_parquet(results_dir / "episodes.parquet")
    if (results_dir / "episodes.csv").is_file():
        return pd.read_csv(results_dir / "episodes.csv", dtype=dict.fromkeys(TEXT_CONFIG_COLUMNS, str))
    raise FileNotFoundError(f"no episodes.csv in {results_dir}: run `bilateral-bench evaluate --out "
                            f"{results_dir}` first")


# ------------------------------------------------------------------------------------- running

def run_episode_files(key: str, config: EpisodeConfig) -> dict[str, bytes]:
    """Run one episode; its result files (:func:`episode_files`). Top-level, so that spawned workers and
    Ray tasks import it."""
    from bilateral_env import references_of
    from bilateral_env.metrics import episode_metrics

    start = time.perf_counter()
    policy = cached_policy(config.policy, config.policy_sha256, policy_family(config.policy, config.protocol),
                           references_of(config.env_id))
    record, series, scores = episodes.run_episode(config.env_id, policy, config.seed, **config.env_kwargs())
    metrics = episode_metrics(record) | scores   # the measures, then the env's own score (v2: score_v2)
    return evaluation_files(key, config, metrics, series, time.perf_counter() - start)


EVALUATION = Experiment(run_episode_files, read_stored_episode, result_row)


def _check_policy(policy_spec: str, protocols: Sequence[str] = ALL_PROTOCOLS) -> None:
    try:
        for family in {policy_family(policy_spec, p) for p in protocols}:
            load_policy(policy_spec, family)
    except (ValueError, FileNotFoundError, ImportError) as exc:
        raise BadInputError(f"policy {policy_spec!r}: {exc}") from exc


def evaluate(policy_spec: str, design: Design, out_dir: str | Path, workers: int = 2, progress: bool = True,
             ray: str | None = None):
    """Run (or reuse) every episode of ``design`` under the policy; return the tidy per-episode table.

    The returned DataFrame has one row per episode of the design (config columns, then the metrics of
    bilateral_env.metrics.episode_metrics); ``frame.attrs`` holds ``episodes_run`` and
    ``episodes_reused``. Raises BadInputError before any work if the policy or the design is wrong.
    ``ray``: run the episodes as Ray tasks (engine/scaleout.py), same results as the process pool.
    """
    validate_design(design)
    _check_policy(policy_spec, design.protocols)
    check_workers(workers)
    out_dir = Path(out_dir)
    ran = run_experiment(EVALUATION, episode_configs(policy_spec, design), out_dir, workers, progress, ray)
    frame = results_frame(ran)
    write_tables(frame, out_dir)
    frame.attrs.update(ran.attrs)
    return frame


def check_workers(workers: int) -> None:
    if workers < 1:
        raise BadInputError(f"workers must be at least 1, got {workers}")


# ------------------------------------------------------------------------------------- command line

def parse_seeds(tokens: Sequence[str]) -> tuple[int, ...]:
    """Seeds as written: ``["4"]`` is seed 4; ``["0", "1", "2"]``, ``["0,1,2"]`` and ``["0-2"]`` (both ends
    included) are seeds 0, 1, 2; forms mix (``["0-2,7"]``). A count of seeds is ``--n-seeds``."""
    seeds: list[int] = []
    for token in tokens:
        for item in token.split(","):
            seeds += _seed_item(item.strip(), token)
    return tuple(seeds)


def _seed_item(item: str, token: str) -> list[int]:
    first, dash, last = item.partition("-")
    if not (first.isdigit() and (not dash or last.isdigit())):
        raise BadInputError(f"--seeds: {token!r} is not a seed list; write seeds as '4', '0 1 2', '0,1,2' "
                            "or a range '0-9'")
    if dash and int(last) < int(first):
        raise BadInputError(f"--seeds: the range {item!r} runs backwards")
    return list(range(int(first), int(last if dash else first) + 1))


def add_seed_arguments(parser: argparse.ArgumentParser, default: Sequence[int]) -> None:
    """--seeds (a list) or --n-seeds (a count); read them with :func:`seeds_from_args`."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--seeds", nargs="+", default=None, metavar="SEED",
                       help=f"seeds: '4' is seed 4; '0 1 2', '0,1,2' or a range '0-9' (default {_seeds_text(default)})")
    group.add_argument("--n-seeds", type=int, default=None, metavar="N", help="seeds 0 to N-1")
    parser.set_defaults(default_seeds=tuple(default))


def seeds_from_args(args: argparse.Namespace) -> tuple[int, ...]:
    if args.n_seeds is not None:
        if args.n_seeds < 1:
            raise BadInputError(f"--n-seeds must be at least 1, got {args.n_seeds}")
        return tuple(range(args.n_seeds))
    return parse_seeds(args.seeds) if args.seeds is not None else args.default_seeds


def _seeds_text(seeds: Sequence[int]) -> str:
    return f"{seeds[0]}-{seeds[-1]}" if len(seeds) > 1 else str(seeds[0])


def policy_name(policy_spec: str) -> str:
    """A policy's name in folders and results: the baseline's name, or the model file's stem; for a
    training run's ``<run>/model.zip`` (agents/train.py) the run's folder name, so two agents differ."""
    if not registry.is_file_spec(policy_spec):
        return policy_spec
    path = Path(policy_spec)
    return path.parent.name if path.stem == "model" and path.parent.name else path.stem


def default_out_dir(policy_spec: str) -> Path:
    return Path("results") / "evaluate" / policy_name(policy_spec)


def add_design_arguments(parser: argparse.ArgumentParser) -> None:
    """The design's options (shared with commands that run evaluations)."""
    parser.add_argument("--subjects", nargs="+", default=list(ALL_SUBJECTS), help="subject ids (configs/subjects.yaml)")
    parser.add_argument("--protocols", nargs="+", default=list(ALL_PROTOCOLS), help=f"of {list(ALL_PROTOCOLS)}")
    parser.add_argument("--exercises", nargs="+", default=list(ALL_EXERCISES), help=f"of {list(ALL_EXERCISES)}")
    add_seed_arguments(parser, default=(0,))
    parser.add_argument("--stage", type=int, default=None, help="Brunnstrom stage (default: each protocol's)")
    parser.add_argument("--master", default="ur10", choices=MASTERS)
    parser.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_ray_argument(parser)


def design_from_args(args: argparse.Namespace) -> Design:
    return Design(tuple(args.subjects), tuple(args.protocols), tuple(args.exercises), seeds_from_args(args),
                  args.stage, args.master)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--policy", default="fuzzy",
                        help=f"{' | '.join(registry.names())} | PATH.zip (an SB3 "
                             "model); best_fixed and oracle take each protocol's benchmark family")
    parser.add_argument("--out", default=None, help="results folder (default results/evaluate/<policy name>: the "
                                                    "baseline's name, the model file's stem or a run's folder name)")
    add_design_arguments(parser)


def main(args: argparse.Namespace) -> int:
    out_dir = check_output_dir(args.out or default_out_dir(args.policy), "--out")
    design = design_from_args(args)
    print(f"evaluate: {args.policy} on the paper's patient (the v0 ids: "
          f"{', '.join(ENV_ID_OF[c] for c in design.combos())}); the benchmark's adaptive patient (v1) is "
          "`bilateral-bench benchmark`'s", flush=True)
    frame = evaluate(args.policy, design, out_dir, args.workers, progress=not args.no_progress, ray=args.ray)
    print(f"{len(frame)} episodes ({frame.attrs['episodes_run']} run, {frame.attrs['episodes_reused']} reused) "
          f"-> {out_dir / 'episodes.csv'}; mean raw score {frame['score'].mean():.3f} (summed reward, "
          "configs/score.yaml)")
    for line in normalised_lines(frame):
        print(line)
    return 0


def normalised_lines(frame) -> list[str]:
    """Per family of the frame's protocols: its mean normalised score on the fixed scale
    (benchmarks/normalisation.py) where the family's recorded env ids are the ones run, else why not."""
    from benchmarks.normalisation import normalised_or_why

    lines = []
    for family, rows in frame.groupby(frame["protocol"].map(FAMILY_OF_PROTOCOL), sort=False):
        normalised, why = normalised_or_why(family, rows["env_id"], rows["score"])
        lines.append(f"{family}: {why}" if normalised is None else
                     f"{family}: mean normalised score {float(normalised.mean()):.3f}")
    return lines
