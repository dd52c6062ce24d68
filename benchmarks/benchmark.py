"""``bilateral-bench benchmark``: the reference policies and any agents on held-out patients, per episode family.

    bilateral-bench benchmark [--quick] [--policies NAME|PATH.zip ...] [--families passive active self]
                              --out DIR [--workers 2] [--ray [ADDRESS]]

The design (issue 11, item 5). An episode of a family (``bilateral_env.FAMILIES``) is (env id, subject,
Brunnstrom stage, seed): the held-out subjects S8, S9, S10 x stages 5, 6, 7 x seeds 0-9, the family's
two env ids alternating by seed (even seeds the first id, odd seeds the second): 90 episodes per family
and policy. ``--quick``: S8, stages 5 and 7, seeds 0 and 1 (4 per family and policy).

Per episode: the raw score is the sum of the env's rewards (``Rollout.score``); each info key
``metric_<name>`` (a float per step, in the unit its name gives) enters as its mean over the steps the
episode ran; ``stopped`` says whether the watchdog's ``safety_stop`` ended it, with the reason.

Normalised score, per family, as D4RL does it: with the mean raw scores over the family's episodes of
the references, ``worst`` = the lower of limp's and stiff's and ``oracle`` = the oracle's, each episode's
``norm = (raw - worst) / (oracle - worst)``: 0 is the worse constant extreme, 1 the privileged oracle.
A family whose run lacks limp, stiff or oracle (or whose oracle is not above worst) is reported in raw scores only,
and the report says why. Per policy: the mean over its episodes with a 95 % percentile bootstrap CI
(resampling episodes, :data:`N_RESAMPLES` resamples, fixed seed). Paired comparisons resample the
differences of the same episodes (same env id, subject, stage and seed).

A thin command over the experiment engine (engine/experiment.py; its statistics engine/stats.py).
Outputs under ``--out``: ``episodes/<key>.json`` (one per policy x episode, written atomically; the key
is the hash of the episode's config and of the files it reads, engine/keys.py, so a rerun reuses what
is valid and reruns only what is missing, corrupt or stale), ``episodes.csv`` (one row per policy x
episode), ``summary.json`` (:func:`summary_document`), ``report.md``, ``figures/benchmark.png`` and
``criterion.json`` (issue 20's criterion per family on the D4RL and the headroom scale, a verdict on the
held-out design only: benchmarks/headroom.py), ``learned.json`` (issue 21's criterion per trained agent:
benchmarks/learned.py) and
``reference_scores.json`` (this run's reference raw scores, benchmarks/normalisation.py; with
``--refresh-reference-scores`` a full run also replaces the package's record, the fixed scale).
An unknown policy or family, or a missing model file, is refused before any episode runs.
"""

from __future__ import annotations

import argparse
import dataclasses
import io
import json
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from benchmarks import headroom, learned, runner
from benchmarks.normalisation import REFERENCE_FILE, record_from_frame, write_record
from benchmarks.runner import BadInputError, policy_name
from bilateral_env import (
    BEHAVIOUR_OF_VERSION,
    BRUNNSTROM_STAGES,
    FAMILIES,
    HELD_OUT_SUBJECTS,
    PATIENT_FAMILIES,
    references_of,
)
from bilateral_env.score import SCORE_FILES
from controllers import registry
from engine.atomic import atomic_write_bytes, check_output_dir
from engine.experiment import Experiment, cached_policy, document_bytes, field_reader, run_experiment
from engine.keys import model_sha256
from engine.policies import BENCHMARK_POLICIES, FAMILY_REFERENCES, load_policy
from engine.rollout import Rollout, metric_means, rollout_by_id
from engine.scaleout import add_ray_argument
from engine.stats import (
    BOOTSTRAP_SEED,
    CI_LEVEL,
    MIN_PAIRS,
    N_RESAMPLES,
    Difference,
    bootstrap_ci,
    ci_excludes_zero,
    paired_difference,
)

# The pairs the report compares (a - b), issue 11's "what it must show"; "best of" resolves per family.
BEST_OF_SCHEDULERS = ("fuzzy", "best_fixed")
COMPARISONS = (("fuzzy", "best_fixed"), ("oracle", BEST_OF_SCHEDULERS), ("limp", "fuzzy"), ("stiff", "fuzzy"))
UNIT_PAIRS = {"m_s3": "m/s^3", "m_s2": "m/s^2", "m_s": "m/s"}   # a metric's last two words, before UNIT_SUFFIXES
UNIT_SUFFIXES = {"mm": "mm", "m": "m", "n": "N", "s": "s", "deg": "deg", "rad": "rad", "j": "J", "w": "W",
                 "pct": "%", "percent": "%", "frac": "fraction"}
FIGURE_NAME = "benchmark.png"
# The spastic patient's (v2) held-out seeds come from their own stream (issue 20, item 5): a
# SeedSequence spawn key that no training default reaches (training seeds are small integers: a
# config's seed plus the env's index, the reference search's 1000-1001), so no training episode starts
# from a benchmark seed. The v1 design keeps its seeds 0-9.
SEED_ENTROPY, SEED_SPAWN_KEY = 20, (2,)


def benchmark_seeds(n: int) -> tuple[int, ...]:
    """The first ``n`` held-out seeds of the v2 benchmark (32-bit words of SeedSequence(SEED_ENTROPY,
    spawn_key=SEED_SPAWN_KEY)); the first n of any larger draw."""
    words = np.random.SeedSequence(SEED_ENTROPY, spawn_key=SEED_SPAWN_KEY).generate_state(max(n, 1), np.uint32)
    return tuple(int(w) for w in words[:n])


# ------------------------------------------------------------------------------------- the design

@dataclass(frozen=True)
class BenchmarkDesign:
    """The patients and seeds of every family's episodes; ``max_steps`` cuts episodes (tests only)."""

    subjects: tuple[str, ...] = HELD_OUT_SUBJECTS
    stages: tuple[int, ...] = BRUNNSTROM_STAGES
    seeds: tuple[int, ...] = tuple(range(10))
    max_steps: int | None = None
    patient: str = "v1"      # bilateral_env.PATIENT_FAMILIES: v1 the adaptive patient, v2 the spastic one

    @property
    def families(self) -> dict[str, tuple[str, ...]]:
        return PATIENT_FAMILIES[self.patient]


FULL = BenchmarkDesign()
QUICK = BenchmarkDesign(subjects=("S8",), stages=(5, 7), seeds=(0, 1))
FULL_V2 = BenchmarkDesign(seeds=benchmark_seeds(10), patient="v2")
QUICK_V2 = BenchmarkDesign(subjects=("S8",), stages=(5, 7), seeds=benchmark_seeds(2), patient="v2")
HELD_OUT_DESIGNS = (FULL, FULL_V2)   # the designs issue 20's criterion is judged on (criterion.json's verdict)
DESIGNS = {("v1", False): FULL, ("v1", True): QUICK, ("v2", False): FULL_V2, ("v2", True): QUICK_V2}


@dataclass(frozen=True)
class BenchmarkEpisode:
    """Everything that determines one episode's result (the files it reads enter its key separately)."""

    policy: str
    policy_sha256: str  # of the model file; "" for a reference (its parameters live in code and configs/)
    family: str
    env_id: str
    subject: str
    stage: int
    seed: int
    max_steps: int | None

    def env_kwargs(self) -> dict[str, Any]:
        """``gym.make``'s keyword arguments beside the env id (a shifted episode adds its own)."""
        return {"subject": self.subject, "stage": self.stage}


PAIR_COLUMNS = ("env_id", "subject", "stage", "seed")  # an episode of a family, the same for every policy


def family_episodes(policy_spec: str, family: str, design: BenchmarkDesign, policy_sha256: str = "") -> list[
        BenchmarkEpisode]:
    """The family's episodes under one policy: subjects x stages x seeds, env ids alternating by seed: v1 by
    its value (even seeds the first id), v2 by its position in the design (its seeds are random words)."""
    env_ids = design.families[family]
    def env_id(i: int, seed: int) -> str:
        return env_ids[(seed if design.patient == "v1" else i) % len(env_ids)]
    return [BenchmarkEpisode(policy_spec, policy_sha256, family, env_id(i, seed), subject, stage, seed,
                             design.max_steps)
            for subject in design.subjects for stage in design.stages for i, seed in enumerate(design.seeds)]


def validate(policies: Sequence[str], families: Sequence[str], design: BenchmarkDesign) -> None:
    """BadInputError naming the first wrong input; loads each policy once (per family where it differs)."""
    if not families:
        raise BadInputError("no family given")
    unknown = [f for f in families if f not in FAMILIES]
    if unknown:
        raise BadInputError(f"unknown family(ies) {unknown}: valid are {list(FAMILIES)}")
    if not policies:
        raise BadInputError("no policy given")
    names = [policy_name(p) for p in policies]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise BadInputError(f"policy names must be distinct, {repeated} given more than once (a model file's "
                            "name is its stem)")
    runner.validate_design(runner.Design(subjects=design.subjects, seeds=design.seeds))
    bad_stages = [s for s in design.stages if s not in BRUNNSTROM_STAGES]
    if not design.stages or bad_stages:
        raise BadInputError(f"stages must be Brunnstrom stages {BRUNNSTROM_STAGES}, got {list(design.stages)}")
    if design.max_steps is not None and design.max_steps < 1:
        raise BadInputError(f"max_steps must be at least 1, got {design.max_steps}")
    for spec in policies:
        for family in families if spec in FAMILY_REFERENCES else families[:1]:
            try:
                load_policy(spec, family, design.patient)
            except (ValueError, FileNotFoundError, ImportError) as exc:
                raise BadInputError(f"policy {spec!r}: {exc}") from exc


# ------------------------------------------------------------------------------------- one episode

def episode_result(episode: Rollout) -> dict[str, Any]:
    """What the benchmark keeps of an episode: raw score, step count, the stop and the metric means (the
    env's own per-step decomposition, engine.rollout: the one metric path)."""
    return {"raw": float(episode.score), "steps": int(episode.steps), "stopped": episode.safety_stop is not None,
            "stop_reason": episode.safety_stop or "", "metrics": metric_means(episode.infos)}


def run_episode_files(key: str, config: BenchmarkEpisode) -> dict[str, bytes]:
    """Run one episode; its result file (relative path -> bytes). Top-level, so that spawned workers and
    Ray tasks import it."""
    start = time.perf_counter()
    policy = cached_policy(config.policy, config.policy_sha256, config.family, references_of(config.env_id))
    episode = rollout_by_id(config.env_id, policy, config.seed, max_steps=config.max_steps, **config.env_kwargs())
    return {f"episodes/{key}.json": document_bytes(key, config, result=episode_result(episode),
                                                   wall_s=time.perf_counter() - start)}


read_result = field_reader("result", "not a benchmark result file")


def episode_row(key: str, config: BenchmarkEpisode, document: dict[str, Any]) -> dict[str, Any]:
    """The frame's row of one stored episode: its design, raw score, metric means and stop."""
    result = document["result"]
    return {"family": config.family, "policy": policy_name(config.policy), "env_id": config.env_id,
            "subject": config.subject, "stage": config.stage, "seed": config.seed, "hash": key,
            "raw": result["raw"], **result["metrics"],
            "steps": result["steps"], "stopped": result["stopped"], "stop_reason": result["stop_reason"]}


BENCHMARK = Experiment(run_episode_files, read_result, episode_row)


# ------------------------------------------------------------------------------------- statistics


class Normaliser(NamedTuple):
    """D4RL's normalisation of one family: ``worst`` -> 0, ``oracle`` -> 1 (family mean raw scores)."""

    worst: float
    oracle: float
    worst_policy: str

    def __call__(self, raw: np.ndarray | float) -> np.ndarray | float:
        return (raw - self.worst) / (self.oracle - self.worst)


def family_normaliser(raw_means: Mapping[str, float]) -> Normaliser | str:
    """The family's normaliser from the policies' mean raw scores, or the reason there is none."""
    missing = headroom.missing_references(list(raw_means), ("limp", "stiff", "oracle"))
    if missing:
        return f"{missing}: raw scores only"
    worst_policy = headroom.ordered_extremes(raw_means)[1]
    worst, oracle = raw_means[worst_policy], raw_means["oracle"]
    if not oracle > worst:  # also NaN: a scale that inverts or vanishes would mislead
        return (f"the oracle's mean raw score {oracle:.6g} is not above {worst_policy}'s {worst:.6g}: no scale, "
                "raw scores only")
    return Normaliser(float(worst), float(oracle), worst_policy)


def normalise_frame(frame):
    """Add the ``normalised`` column (NaN where a family has no normaliser); return (frame, normalisers)."""
    frame = frame.copy()
    frame["normalised"] = np.nan
    normalisers: dict[str, Normaliser | str] = {}
    for family, rows in frame.groupby("family", sort=False):
        normaliser = family_normaliser(rows.groupby("policy")["raw"].mean().to_dict())
        normalisers[family] = normaliser
        if isinstance(normaliser, Normaliser):
            frame.loc[rows.index, "normalised"] = normaliser(rows["raw"].to_numpy())
    return frame, normalisers


class PolicyStats(NamedTuple):
    mean: float          # of the normalised score where the family has a normaliser, else of the raw score
    ci: tuple[float, float]
    raw_mean: float
    metrics: dict[str, float]
    stops: int
    episodes: int


def score_column(normaliser: Normaliser | str) -> str:
    return "normalised" if isinstance(normaliser, Normaliser) else "raw"


def policy_stats(rows, column: str, metric_names: Sequence[str]) -> PolicyStats:
    values = rows[column].to_numpy(dtype=np.float64)
    return PolicyStats(float(values.mean()), bootstrap_ci(values), float(rows["raw"].mean()),
                       {m: float(rows[m].mean()) for m in metric_names}, int(rows["stopped"].sum()), len(rows))


def trained_agents(policies) -> list[str]:
    """The policies of a run that the registry does not name: trained agents (model files)."""
    return [name for name in policies if name not in registry.names()]


def family_comparisons(rows, stats: Mapping[str, PolicyStats], column: str) -> tuple[list[Difference], list[str]]:
    """The report's comparisons that the run allows, and a note for each it does not: COMPARISONS, and
    each policy the registry does not name (a trained agent) against the better of the schedulers."""
    done, notes = [], []
    agents = [(name, BEST_OF_SCHEDULERS) for name in trained_agents(stats)]
    for a, b in (*COMPARISONS, *agents):
        if isinstance(b, tuple):
            present = [name for name in b if name in stats]
            if not present:
                notes.append(f"{a} vs the better of {' and '.join(b)}: neither in the run")
                continue
            b = max(present, key=lambda name: stats[name].mean)
        if a in stats and b in stats:
            done.append(paired_difference(rows, a, b, column, PAIR_COLUMNS))
        else:
            notes.append(f"{a} vs {b}: {' and '.join(n for n in (a, b) if n not in stats)} not in the run")
    return done, notes


# ------------------------------------------------------------------------------------- outputs

def summary_document(stats: Mapping[str, Mapping[str, PolicyStats]]) -> dict[str, Any]:
    """``{"families": {FAMILY: {POLICY: {"mean": x, "ci": [lo, hi], "stops": n, "episodes": n}}}}``."""
    return {"families": {family: {policy: {"mean": s.mean, "ci": [s.ci[0], s.ci[1]], "stops": s.stops,
                                           "episodes": s.episodes}
                                  for policy, s in by_policy.items()}
                         for family, by_policy in stats.items()}}


def metric_label(name: str) -> str:
    """A metric's column title: its name, with the unit its last word names (``ms_rms_mm`` -> mm)."""
    words = name.lower().split("_")
    unit = UNIT_PAIRS.get("_".join(words[-2:])) or UNIT_SUFFIXES.get(words[-1])
    return f"{name} ({unit})" if unit else name


def number_text(x: float, digits: int = 3) -> str:
    """x at ``digits`` decimals; "n/a" where not finite; never "-0.000" (a value that rounds to zero)."""
    if not np.isfinite(x):
        return "n/a"
    text = f"{x:.{digits}f}"
    return text[1:] if text.startswith("-") and float(text) == 0.0 else text


def with_ci(mean: float, ci: tuple[float, float]) -> str:
    return f"{number_text(mean)} [{number_text(ci[0])}, {number_text(ci[1])}]"


def report_markdown(stats, comparisons, notes, normalisers, metric_names, design: BenchmarkDesign,
                    wall_s: float, episodes_run: int, reused: int = 0, criteria=None, agent_checks=None) -> str:
    """report.md; ``criteria``: per family issue 20's checks (benchmarks/headroom.py), ``agent_checks`` issue
    21's per trained agent (benchmarks/learned.py), shown after the family's comparisons."""
    lines = ["# Benchmark: gain schedulers on held-out patients", "",
             f"Design: the {design.patient} patient; subjects {', '.join(design.subjects)}; Brunnstrom stages "
             f"{', '.join(map(str, design.stages))}; {_seeds_text(design)}, each family's two env ids alternating "
             "by seed"
             + (f"; episodes cut at {design.max_steps} steps (not comparable with full episodes)"
                if design.max_steps else "") + ".",
             f"Normalised score: 0 = the worse of limp's and stiff's mean raw score, 1 = the oracle's (per family); "
             f"means with {CI_LEVEL:.0%} percentile bootstrap CIs ({N_RESAMPLES} resamples of the episodes, "
             f"seed {BOOTSTRAP_SEED}). Metrics: the per-episode mean of the env's `metric_*` info keys, "
             "averaged over episodes. Stops: episodes ended by the safety watchdog. Raw: the episode's summed "
             f"reward, in the cost units of bilateral_env/configs/{SCORE_FILES[BEHAVIOUR_OF_VERSION[design.patient]]} "
             "(higher is better).",
             f"This run computed {episodes_run} episodes in {wall_s:.0f} s"
             + (" (the rest were reused)." if reused else "."), ""]
    if design in (QUICK, QUICK_V2):
        lines[:0] = ["**Smoke run (`--quick`): 4 episodes per family and policy; not the benchmark's figures.**", ""]
    for family, by_policy in stats.items():
        normaliser = normalisers[family]
        lines += [f"## {family} ({', '.join(design.families[family])})", ""]
        if isinstance(normaliser, Normaliser):
            lines += [f"Scale: 0 = {normaliser.worst_policy} ({normaliser.worst:.4f} raw), "
                      f"1 = oracle ({normaliser.oracle:.4f} raw).", ""]
            score_title = "normalised [95 % CI]"
        else:
            lines += [f"No normalised score: {normaliser}.", ""]
            score_title = "raw [95 % CI]"
        names = metric_names[family]
        header = ["policy", score_title, "raw mean", *map(metric_label, names), "stops / episodes"]
        lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for policy, s in sorted(by_policy.items(), key=lambda item: -item[1].mean):
            cells = [policy, with_ci(s.mean, s.ci), number_text(s.raw_mean, 4),
                     *(number_text(s.metrics[m]) for m in names), f"{s.stops} / {s.episodes}"]
            lines.append("| " + " | ".join(cells) + " |")
        if not names:
            lines += ["", "The env reports no `metric_*` info keys."]
        lines += ["", f"Paired differences ({score_title.split(' ')[0]}, a - b over the same episodes):", ""]
        if comparisons[family]:
            lines += ["| a - b | mean [95 % CI] | pairs | CI excludes 0 |", "|---|---|---|---|"]
            for c in comparisons[family]:
                excludes = ("yes" if ci_excludes_zero(c.ci) else "no") if c.pairs >= MIN_PAIRS else (
                    f"no verdict (n < {MIN_PAIRS} pairs, as compare)")
                lines.append(f"| {c.a} - {c.b} | {with_ci(c.mean, c.ci)} | {c.pairs} | {excludes} |")
        lines += [f"- not compared: {note}" for note in notes[family]]
        lines.append("")
        if criteria is not None:
            lines += headroom.criterion_markdown(family, criteria[family], design in HELD_OUT_DESIGNS)
        if agent_checks is not None:
            lines += learned.learned_markdown(agent_checks[family])
    lines += [f"![normalised score per policy and family](figures/{FIGURE_NAME})", ""]
    return "\n".join(lines)


def _seeds_text(design: BenchmarkDesign) -> str:
    if design.patient == "v1":
        return f"seeds {min(design.seeds)}-{max(design.seeds)} ({len(design.seeds)})"
    return (f"{len(design.seeds)} seeds, the first of SeedSequence({SEED_ENTROPY}, spawn_key={SEED_SPAWN_KEY})'s "
            "32-bit words (a stream no training default reaches)")


def _figure_bytes(stats, normalisers, design: BenchmarkDesign) -> bytes:
    from benchmarks.reports.plots import benchmark_figure

    patients = (f"subjects {', '.join(design.subjects)}; Brunnstrom stages {', '.join(map(str, design.stages))}; "
                f"{len(design.seeds)} seeds")
    fig = benchmark_figure({f: {p: (s.mean, s.ci) for p, s in by_policy.items()} for f, by_policy in stats.items()},
                           {f: isinstance(n, Normaliser) for f, n in normalisers.items()},
                           f"Benchmark: score per policy and family (95 % bootstrap CI)\n{patients}")
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    return buffer.getvalue()


# ------------------------------------------------------------------------------------- running

class BenchmarkResult(NamedTuple):
    frame: Any                                   # pandas DataFrame of episodes.csv
    stats: dict[str, dict[str, PolicyStats]]     # family -> policy -> stats
    summary: dict[str, Any]                      # summary.json's document
    episodes_run: int
    episodes_reused: int


def beside_rows(frame, beside: Path, families: Sequence[str]):
    """The rows of another run's episodes.csv (``beside``: a committed snapshot) for this run's families
    and the policies this run did not compute, on exactly this run's episodes; BadInputError otherwise.
    They are not rerun: the caller vouches that the envs and references are the snapshot's (the rollout
    fingerprint of scripts/rollout_fingerprint.py)."""
    import pandas as pd

    path = Path(beside) / "episodes.csv"
    if not path.is_file():
        raise BadInputError(f"--beside {beside}: no episodes.csv there")
    other = pd.read_csv(path)
    other = other[other["family"].isin(families) & ~other["policy"].isin(set(frame["policy"]))]
    for family, rows in other.groupby("family", sort=False):
        ours = set(frame.loc[frame["family"] == family, list(PAIR_COLUMNS)].itertuples(index=False, name=None))
        for policy, policy_rows in rows.groupby("policy", sort=False):
            theirs = set(policy_rows[list(PAIR_COLUMNS)].itertuples(index=False, name=None))
            if theirs != ours:
                raise BadInputError(f"--beside {beside}: {policy}'s {family} episodes are not this run's design "
                                    f"({len(theirs)} episodes, {len(theirs & ours)} in common with its {len(ours)})")
    return other


def benchmark(policies: Sequence[str] = BENCHMARK_POLICIES, families: Sequence[str] = tuple(FAMILIES),
              design: BenchmarkDesign = FULL, out_dir: str | Path = "results/benchmark", workers: int = 2,
              progress: bool = True, ray: str | None = None, beside: str | Path | None = None) -> BenchmarkResult:
    """Run (or reuse) every policy x family episode and write the outputs (module docstring); ``ray``: as Ray
    tasks (engine/scaleout.py), with the process pool's results; ``beside``: another run's folder whose
    other policies' rows join the report (:func:`beside_rows`)."""
    policies, families = list(policies), list(families)
    validate(policies, families, design)
    runner.check_workers(workers)
    start = time.perf_counter()
    configs = [config for spec in policies for config in policy_episodes(spec, families, design)]
    frame = run_experiment(BENCHMARK, configs, out_dir, workers, progress, ray)
    episodes_run, episodes_reused = frame.attrs["episodes_run"], frame.attrs["episodes_reused"]
    joined = None
    if beside is not None:
        import pandas as pd

        joined = beside_rows(frame, Path(beside), families)
        frame = pd.concat([frame, joined], ignore_index=True)
    frame, stats, summary = _write_outputs(frame, design, Path(out_dir), time.perf_counter() - start, episodes_run,
                                           beside=None if joined is None else (Path(beside), joined))
    return BenchmarkResult(frame, stats, summary, episodes_run, episodes_reused)


def policy_episodes(spec: str, families: Sequence[str], design: BenchmarkDesign) -> list[BenchmarkEpisode]:
    """One policy's episodes of every family, the model file's digest in each."""
    return [config for family in families for config in family_episodes(spec, family, design, model_sha256(spec))]


def _write_outputs(frame, design: BenchmarkDesign, out_dir: Path, wall_s: float, episodes_run: int,
                   beside: tuple[Path, Any] | None = None):
    frame, normalisers = normalise_frame(frame)
    fixed = ["family", "policy", "env_id", "subject", "stage", "seed", "hash", "raw", "normalised"]
    tail = ["steps", "stopped", "stop_reason"]
    metric_columns = [c for c in frame.columns if c not in fixed and c not in tail]
    frame = frame[fixed + metric_columns + tail]
    stats, comparisons, notes, metric_names, criteria, agent_checks = {}, {}, {}, {}, {}, {}
    for family, rows in frame.groupby("family", sort=False):
        column = score_column(normalisers[family])
        metric_names[family] = [m for m in metric_columns if rows[m].notna().any()]
        stats[family] = {policy: policy_stats(policy_rows, column, metric_names[family])
                         for policy, policy_rows in rows.groupby("policy", sort=False)}
        comparisons[family], notes[family] = family_comparisons(rows, stats[family], column)
        criteria[family] = headroom.family_checks(rows, PAIR_COLUMNS)
        agent_checks[family] = learned.family_agent_checks(rows, trained_agents(stats[family]), column, PAIR_COLUMNS)
    summary = summary_document(stats)
    atomic_write_bytes(out_dir / "episodes.csv", frame.to_csv(index=False).encode())
    atomic_write_bytes(out_dir / "summary.json", (json.dumps(summary, indent=2) + "\n").encode())
    document = headroom.criterion_document(criteria, headroom.design_record(design, design in HELD_OUT_DESIGNS))
    atomic_write_bytes(out_dir / "criterion.json", (json.dumps(document, indent=2) + "\n").encode())
    atomic_write_bytes(out_dir / "learned.json",
                       (json.dumps(learned.learned_document(agent_checks), indent=2) + "\n").encode())
    atomic_write_bytes(out_dir / "figures" / FIGURE_NAME, _figure_bytes(stats, normalisers, design))
    joined = 0 if beside is None else len(beside[1])
    report = report_markdown(stats, comparisons, notes, normalisers, metric_names, design, wall_s, episodes_run,
                             reused=len(frame) - episodes_run - joined, criteria=criteria, agent_checks=agent_checks)
    if beside is not None:
        names = ", ".join(sorted(set(beside[1]["policy"])))
        report = report.replace("\n\n## ", f"\n\n{joined} episodes ({names}) are {beside[0]}'s rows, not rerun "
                                "(--beside: the same envs and references, by the rollout fingerprint).\n\n## ", 1)
    if design.patient == "v2":
        policies = sorted({p for by_policy in stats.values() for p in by_policy})
        report += example_episodes_markdown(list(stats), design, out_dir, policies)
    atomic_write_bytes(out_dir / "report.md", report.encode())
    write_record(record_from_frame(frame, design), out_dir / "reference_scores.json")
    return frame, stats, summary


def example_episodes_markdown(families: Sequence[str], design: BenchmarkDesign, out_dir: Path,
                              policies: Sequence[str]) -> str:
    """The v2 report's example episodes (benchmarks/reports/patient_timeline.py): per family a figure of the
    patient's states beside the gains of each reference the run has, written under figures/, and a
    table of the states."""
    from benchmarks.reports import patient_timeline as timeline
    from bilateral_env.score import score_config_for

    shown = [p for p in timeline.TIMELINE_POLICIES if p in policies]
    if not shown:
        return ""

    comfort = score_config_for("spastic").force_comfort_n
    lines = ["", "## What the patient did: one example episode per family", "",
             "The design's first subject at stage 5, its first seed, the family's first env id, under "
             f"{', '.join(shown)}: the affected arm's states as the oracle reads them (a "
             f"state is marked where its feature exceeds {timeline.ACTIVE_LEVEL}), the slave's force against the "
             "comfort force, and the slave's gains (mean over the axes).", ""]
    for family in families:
        env_id, subject, seed = design.families[family][0], design.subjects[0], design.seeds[0]
        title = f"{env_id}, {subject}, stage 5, seed {seed}"
        runs = timeline.example_episodes(env_id, subject, 5, seed, family, shown, design.max_steps)
        name = f"timeline_{family}.png"
        atomic_write_bytes(out_dir / "figures" / name, timeline.timeline_figure(family, title, runs, comfort))
        lines += [f"### {family}: {title}", "", f"![{family}](figures/{name})", "", timeline.state_summary(runs), ""]
    return "\n".join(lines)


# ------------------------------------------------------------------------------------- command line

def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--quick", action="store_true", help="S8, stages 5 and 7, seeds 0-1 (a smoke run)")
    parser.add_argument("--policies", nargs="+", default=list(BENCHMARK_POLICIES),
                        help=f"policy names {list(registry.names())} or agent .zip paths "
                             f"(default: {' '.join(BENCHMARK_POLICIES)})")
    parser.add_argument("--families", nargs="+", default=list(FAMILIES), help=f"of {list(FAMILIES)}")
    parser.add_argument("--out", required=True, help="results folder (resumed if it holds a run)")
    parser.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--max-steps", type=int, default=None,
                        help="cut every episode after N steps (for tests; scores not comparable)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--patient", choices=sorted({p for p, _ in DESIGNS}), default="v1",
                        help="v1: the adaptive patient (seeds 0-9); v2: the spastic patient (issue 20; its own "
                             "seed stream and references_v2.yaml)")
    parser.add_argument("--refresh-reference-scores", action="store_true",
                        help=f"replace {REFERENCE_FILE.name}, the fixed scale of get_normalized_score, with this "
                             "run's (a full run of every reference only)")
    parser.add_argument("--beside", type=Path, default=None,
                        help="another run's folder (e.g. the committed docs/results/benchmark): its rows of the "
                             "policies this run does not compute join the report, not rerun")
    add_ray_argument(parser)


def main(args: argparse.Namespace) -> int:
    design = dataclasses.replace(DESIGNS[args.patient, args.quick], max_steps=args.max_steps)
    if args.refresh_reference_scores and (design != FULL or set(args.families) != set(FAMILIES) or args.beside
                                          or not {"limp", "stiff", "oracle"} <= set(args.policies)):
        raise BadInputError("--refresh-reference-scores needs the full design (no --quick, --max-steps), every "
                            "family and the limp, stiff and oracle policies")
    result = benchmark(args.policies, args.families, design, check_output_dir(args.out, "--out"), args.workers,
                       progress=not args.no_progress, ray=args.ray, beside=args.beside)
    print(f"{len(result.frame)} episodes ({result.episodes_run} run, {result.episodes_reused} reused) -> "
          f"{Path(args.out) / 'report.md'}")
    if args.refresh_reference_scores:
        write_record(record_from_frame(result.frame, design), REFERENCE_FILE)
        print(f"reference scores refreshed: {REFERENCE_FILE}")
    return 0
