"""``bilateral-bench compare``: the baselines and trained agents on held-out subjects, paired against fuzzy.

    bilateral-bench compare --agents runs/A runs/B [--families passive active self] [--seeds 0-4]
                            [--out results/compare] [--workers 2]

Every policy goes through the same runner (:func:`benchmarks.runner.evaluate`) and so the same metric code
(bilateral_env/metrics.py): the fuzzy, fixed and stiff baselines on every requested family, each trained
agent (its run directory's ``model.zip``) on its own family only (the family whose env ids hold the
agent's ``config.json`` env_ids, or a distillation run's family and patient), on the patient the agents
were trained on (the paper's, v0, or the benchmark's v1 / v2 ids; one per run). The design: held-out
subjects S8-S10 x the family's protocols and exercises x seeds 0-4, each protocol at its own Brunnstrom
stage (000 Table 2).

Statistics (engine/stats.py, every report's). Episodes of a policy and of fuzzy are paired by (subject,
protocol, exercise, stage, master, seed): the same patient, exercise and noise seed. Per metric the
difference policy - fuzzy of each pair enters the Wilcoxon signed-rank test (scipy.stats.wilcoxon,
two-sided; it decides the verdict) and the paired t-test (reported beside it). Pairs with a NaN (no deviation
D in the self protocols) are left out. SDs are sample SDs (ddof = 1). A learned agent "beats fuzzy" in a
family when its mean composite score is higher and the Wilcoxon p is below ALPHA; nothing is tuned toward
that outcome. Below MIN_PAIRS pairs there is no verdict (and no "better"/"worse" in the tables): the
smallest two-sided p of the exact signed-rank test on n pairs is 2 / 2^n, which is 0.0625 at n = 5, so
below 6 pairs the test cannot reach p < 0.05 whatever the data.

Writes under ``--out``: ``episodes/<policy>/`` (the runner's resumable per-episode results),
``results.csv`` (all episodes, with ``label`` and ``family`` columns), ``stats.csv`` (the paired tests),
``report.md`` (and ``report.html`` when the markdown package is installed) and ``figures/*.png``.
A missing run directory, model, config.json or an agent of an unknown family is refused before any
episode runs.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.runner import (
    ALL_EXERCISES,
    BadInputError,
    Design,
    add_seed_arguments,
    evaluate,
    seeds_from_args,
    validate_design,
)
from bilateral_env import ENV_IDS, FAMILY_OF_PROTOCOL, HELD_OUT_SUBJECTS, PAPER_FAMILIES, PATIENT_FAMILIES
from bilateral_env.score import TERMS
from engine.policies import BASELINE_NAMES, load_policy
from engine.scaleout import add_ray_argument, ray_session
from engine.stats import ALPHA, MIN_PAIRS, paired_test, paired_values

BASELINES = BASELINE_NAMES
AGAINST = "fuzzy"   # what every policy is compared against (not a reference policy of the benchmark)
DEFAULT_SEEDS = tuple(range(5))
PAIR_KEYS = ("subject", "protocol", "exercise", "stage", "master", "seed")
# The compared metrics (names of bilateral_env.metrics.episode_metrics) and whether higher is better.
METRICS = {"score": True, **{f"score_{term}": True for term in TERMS},
           "master_rms_mm": False, "ms_rms_mm": False, "deviation_rms_mm": False,
           "intention_master_rms_mm": False, "intention_slave_rms_mm": False,
           "force_master_mean_n": False, "force_slave_mean_n": False, "safety_stops": False}
EXAMPLE_SUBJECT = "S9"  # the trajectory plots' episode: the middle held-out subject when it ran
# Each patient's families (bilateral_env): an agent is compared on the patient it was trained on.
FAMILIES_OF_PATIENT = {"v0": PAPER_FAMILIES, **PATIENT_FAMILIES}


# ------------------------------------------------------------------------------------- agents

@dataclass(frozen=True)
class Agent:
    """A trained agent's run directory (agents/train.py) and the family it was trained on."""

    label: str
    run_dir: Path
    model: Path
    family: str
    trained_subjects: tuple[str, ...]
    patient: str = "v0"   # the patient of its env ids (FAMILIES_OF_PATIENT)

    @property
    def learning_curve(self) -> Path:
        return self.run_dir / "learning_curve.csv"


def read_agent(run_dir: str | Path) -> Agent:
    """The agent of a run directory; BadInputError naming what is missing or not understood."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise BadInputError(f"agent run directory not found: {run_dir}")
    model, config_path = run_dir / "model.zip", run_dir / "config.json"
    for path, what in ((model, "model"), (config_path, "config")):
        if not path.is_file():
            raise BadInputError(f"agent {run_dir}: no {what} file {path.name} (is the training finished?)")
    try:
        config = json.loads(config_path.read_text())
        env_ids = agent_env_ids(config)
        trained_subjects = tuple(config["population"]["subjects"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise BadInputError(f"agent {run_dir}: unreadable {config_path.name} ({exc!r})") from exc
    found = [(patient, f) for patient, families in FAMILIES_OF_PATIENT.items() for f, ids in families.items()
             if env_ids and set(env_ids) <= set(ids)]
    if not found:
        known = {p: {f: list(ids) for f, ids in fams.items()} for p, fams in FAMILIES_OF_PATIENT.items()}
        raise BadInputError(f"agent {run_dir}: env_ids {list(env_ids)} are not of one protocol family of one "
                            f"patient {known}")
    patient, family = found[0]
    return Agent(run_dir.resolve().name, run_dir, model, family, trained_subjects, patient)


def agent_env_ids(config: dict[str, Any]) -> tuple[str, ...]:
    """The env ids an agent was trained on: a `train` run's ``env_ids``; a `distill` run's family of its
    patient (agents/config.py DistillConfig: ``family``, ``patient``, v1 where a run predates the key)."""
    if "env_ids" in config:
        return tuple(config["env_ids"])
    patient, family = config.get("patient", "v1"), config["family"]
    if patient not in PATIENT_FAMILIES or family not in PATIENT_FAMILIES[patient]:
        raise ValueError(f"patient {patient!r} / family {family!r}: valid patients {sorted(PATIENT_FAMILIES)}, "
                         f"families {list(PATIENT_FAMILIES['v1'])}")
    return tuple(PATIENT_FAMILIES[patient][family])


def family_design(family: str, subjects: Sequence[str], seeds: Sequence[int],
                  exercises: Sequence[str] | None, patient: str = "v0") -> Design:
    """The family's (protocol, exercise) pairs, restricted to ``exercises`` when given, on ``patient``."""
    combos = [ENV_IDS[env_id] for env_id in PAPER_FAMILIES[family]
              if exercises is None or ENV_IDS[env_id][1] in exercises]
    if not combos:
        raise BadInputError(f"family {family!r} has no episode with exercises {list(exercises or [])}; its "
                            f"env ids are {list(FAMILIES_OF_PATIENT[patient][family])}")
    return union_design([combos], subjects, seeds, patient)


def union_design(combo_lists: Sequence[Sequence[tuple[str, str]]], subjects: Sequence[str],
                 seeds: Sequence[int], patient: str = "v0") -> Design:
    combos = [c for combos in combo_lists for c in combos]
    design = Design(tuple(subjects), tuple(dict.fromkeys(p for p, _ in combos)),
                    tuple(dict.fromkeys(e for _, e in combos)), tuple(seeds), patient=patient)
    # The cross product protocols x exercises must give exactly these pairs (true of PAPER_FAMILIES: the
    # families share no protocol and the self protocols have only the square).
    assert sorted(design.combos()) == sorted(set(combos)), (design.combos(), combos)
    validate_design(design)
    return design


# ------------------------------------------------------------------------------------- statistics

def stats_table(results, against: str = AGAINST):
    """Per family, policy and metric: n, mean, SD and the paired test against ``against`` (fuzzy).

    ``against``'s own rows carry its mean and SD and no test.
    """
    import pandas as pd

    rows = []
    for family, in_family in results.groupby("family", sort=False):
        for label in in_family["label"].unique():
            mine = in_family[in_family["label"] == label]
            for metric, higher_is_better in METRICS.items():
                row = {"family": family, "label": label, "metric": metric, "higher_is_better": higher_is_better,
                       "n": int(mine[metric].notna().sum()), "mean": float(mine[metric].mean()),
                       "sd": float(mine[metric].std(ddof=1)) if len(mine) > 1 else math.nan}
                if label != against:
                    test = paired_test(*paired_values(in_family, label, metric, against, PAIR_KEYS))
                    row |= {"n_pairs": test.n_pairs, "difference": test.mean_difference,
                            "sd_difference": test.sd_difference, "wilcoxon_p": test.wilcoxon_p,
                            "ttest_p": test.ttest_p}
                rows.append(row)
    return pd.DataFrame(rows)


# ------------------------------------------------------------------------------------- verdicts

@dataclass(frozen=True)
class Verdict:
    """Whether a learned agent beats fuzzy on the composite score in its family."""

    family: str
    label: str
    n_pairs: int
    difference: float          # mean score difference, agent - fuzzy
    wilcoxon_p: float
    ttest_p: float
    safety_stops: int
    fuzzy_safety_stops: int

    @property
    def decidable(self) -> bool:
        return self.n_pairs >= MIN_PAIRS

    @property
    def beats(self) -> bool:
        return bool(self.decidable and self.difference > 0 and self.wilcoxon_p < ALPHA)

    @property
    def meets_target(self) -> bool:
        """Issue 5's target: beats fuzzy and has no more safety stops than fuzzy."""
        return self.beats and self.safety_stops <= self.fuzzy_safety_stops

    @property
    def text(self) -> str:
        stops = f"safety stops {self.safety_stops} vs fuzzy {self.fuzzy_safety_stops}"
        if not self.decidable:
            return (f"{self.family}, {self.label}: no verdict: n = {self.n_pairs} pairs, and with n < {MIN_PAIRS} "
                    f"a two-sided Wilcoxon signed-rank test cannot reach p < {ALPHA} (mean difference "
                    f"{self.difference:+.4f}); {stops}")
        outcome = "learned beats fuzzy" if self.beats else "does not beat fuzzy"
        return (f"{self.family}, {self.label}: {outcome} on the composite score (p = {_p(self.wilcoxon_p)}, "
                f"Wilcoxon, n = {self.n_pairs}; paired t p = {_p(self.ttest_p)}; mean difference "
                f"{self.difference:+.4f}); {stops}")


def verdicts(results, table, agents: Sequence[Agent]) -> list[Verdict]:
    out = []
    for agent in agents:
        row = table[(table["family"] == agent.family) & (table["label"] == agent.label)
                    & (table["metric"] == "score")].iloc[0]
        stops = _stops(results, agent.family, agent.label)
        out.append(Verdict(agent.family, agent.label, int(row["n_pairs"]), float(row["difference"]),
                           float(row["wilcoxon_p"]), float(row["ttest_p"]), stops,
                           _stops(results, agent.family, AGAINST)))
    return out


def _stops(results, family: str, label: str) -> int:
    return int(results[(results["family"] == family) & (results["label"] == label)]["safety_stops"].sum())


# ------------------------------------------------------------------------------------- the report

@dataclass(frozen=True)
class Comparison:
    results: Any               # every episode (DataFrame): the runner's columns plus label and family
    stats: Any                 # stats_table
    verdicts: list[Verdict]
    families: tuple[str, ...]
    markdown_path: Path | None = None
    html_path: Path | None = None


def _p(p: float) -> str:
    return "–" if p is None or math.isnan(p) else f"{p:.2g}"


def _num(value: float, digits: int = 3) -> str:
    return "–" if value is None or math.isnan(value) else f"{value:.{digits}f}"


def _digits(metric: str) -> int:
    return 4 if metric.startswith("score") else 2


def _effect(row) -> str:
    """'better' / 'worse' when the Wilcoxon test is significant at ALPHA, 'n.s.' when not, and 'n < 6'
    when too few pairs leave the test nothing to say."""
    if row["n_pairs"] < MIN_PAIRS:
        return f"n < {MIN_PAIRS}"
    if math.isnan(row["wilcoxon_p"]) or row["wilcoxon_p"] >= ALPHA or row["difference"] == 0:
        return "n.s."
    return "better" if (row["difference"] > 0) == bool(row["higher_is_better"]) else "worse"


def _markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header),
            *("| " + " | ".join(row) + " |" for row in rows)]


def family_markdown(table, family: str) -> list[str]:
    """The family's per-metric tables: mean +- SD per policy; difference to fuzzy with its p-values."""
    in_family = table[table["family"] == family]
    labels = list(in_family["label"].unique())
    others = [label for label in labels if label != AGAINST]
    cell = {(r["label"], r["metric"]): r for _, r in in_family.iterrows()}

    def mean_sd(label: str, metric: str) -> str:
        r = cell[(label, metric)]
        return f"{_num(r['mean'], _digits(metric))} ± {_num(r['sd'], _digits(metric))}"

    lines = ["", "### Mean ± SD per policy", ""]
    lines += _markdown_table(["metric", *labels], [[m, *(mean_sd(lb, m) for lb in labels)] for m in METRICS])
    lines += ["", "### Difference to fuzzy (policy − fuzzy), Wilcoxon p / paired t p", ""]
    rows = []
    for m in METRICS:
        row = [f"{m} ({'higher' if METRICS[m] else 'lower'} is better)"]
        for lb in others:
            r = cell[(lb, m)]
            row.append(f"{r['difference']:+.{_digits(m)}f} ({_p(r['wilcoxon_p'])} / {_p(r['ttest_p'])}) {_effect(r)}"
                       if not math.isnan(r["difference"]) else "–")
        rows.append(row)
    lines += _markdown_table(["metric", *others], rows)
    return lines


def safety_markdown(results, family: str) -> list[str]:
    in_family = results[results["family"] == family]
    rows = []
    for label, group in in_family.groupby("label", sort=False):
        stopped = group[group["safety_stops"] > 0]
        reasons = sorted({str(r).split(" ")[0] for r in stopped["safety_stop_reason"]})
        rows.append([label, str(int(group["safety_stops"].sum())), str(len(group)), ", ".join(reasons) or "–"])
    return ["", "### Safety stops", "", *_markdown_table(["policy", "stops", "episodes", "reasons"], rows)]


def read_learning_curve(path: Path) -> dict[str, np.ndarray] | None:
    """The curve of agents/callbacks.LearningCurve (timesteps, mean_score, sd_score), None without rows."""
    import pandas as pd

    if not path.is_file():
        return None
    frame = pd.read_csv(path)
    if frame.empty:
        return None
    return {c: frame[c].to_numpy(dtype=float) for c in ("timesteps", "mean_score", "sd_score")}


def learning_curves_markdown(results, agents: Sequence[Agent], family: str, figures_dir: Path) -> list[str]:
    from benchmarks.reports import plots
    from benchmarks.reports.report import _image

    mine = [a for a in agents if a.family == family]
    if not mine:
        return []
    curves = {a.label: c for a in mine if (c := read_learning_curve(a.learning_curve)) is not None}
    missing = [a.label for a in mine if a.label not in curves]
    lines = ["", "### Learning curves", ""]
    if missing:
        lines.append(f"No learning-curve rows for {', '.join(missing)} (learning_curve.csv missing or empty).")
    if curves:
        fuzzy_mean = float(results[(results["family"] == family) & (results["label"] == AGAINST)]["score"].mean())
        fig = plots.learning_curves_figure(curves, fuzzy_mean, f"fuzzy, held-out mean {fuzzy_mean:.3f}",
                                           f"{family}: training episode score")
        lines += ["Training episodes are drawn from the training population (S1-S7, stages 5-7, varied patient "
                  "parameters); the line is fuzzy's mean score on the held-out episodes of this comparison.", "",
                  _image(fig, figures_dir, f"learning_curves_{family}", f"learning curves {family}")]
    return lines


def example_episodes_markdown(results, family: str, figures_dir: Path, out_dir: Path) -> list[str]:
    """Trajectories and gains of the same held-out episode (subject, exercise, seed) under every policy."""
    from benchmarks.reports import plots
    from benchmarks.reports.report import _image
    from benchmarks.runner import load_series

    in_family = results[results["family"] == family]
    subjects = list(dict.fromkeys(in_family["subject"]))
    subject = EXAMPLE_SUBJECT if EXAMPLE_SUBJECT in subjects else subjects[0]
    first = in_family[in_family["subject"] == subject].iloc[0]
    episode = in_family[(in_family["subject"] == subject) & (in_family["env_id"] == first["env_id"])
                        & (in_family["seed"] == first["seed"])]
    lines = ["", f"### One held-out episode: {first['env_id']}, {subject}, seed {first['seed']}", ""]
    for _, row in episode.iterrows():
        series = load_series(out_dir / "episodes" / row["label"], row["hash"])
        title = f"{row['label']}: {row['env_id']}, {subject}, seed {row['seed']}, score {row['score']:.4f}"
        name = f"{family}_{row['label']}"
        patient = {"subject": subject, "stage": int(row["stage"])}
        lines += [_image(plots.trajectories_figure(series, f"trajectories, {title}", **patient), figures_dir,
                         f"trajectories_{name}", f"trajectories {title}"),
                  _image(plots.gains_figure(series, f"gains, {title}", **patient), figures_dir, f"gains_{name}",
                         f"gains {title}")]
    return lines


def verdict_lines(comparison: Comparison) -> list[str]:
    lines = []
    for family in comparison.families:
        mine = [v for v in comparison.verdicts if v.family == family]
        lines += [f"- {v.text}" for v in mine] or [f"- {family}: no trained agent given, nothing to compare"]
    return lines


def report_markdown(comparison: Comparison, agents: Sequence[Agent], out_dir: Path,
                    figures: bool = True) -> str:
    results, table = comparison.results, comparison.stats
    figures_dir = out_dir / "figures"
    design = results.drop_duplicates(list(PAIR_KEYS))
    parts = ["# Learned gain schedulers against the fuzzy baseline",
             f"{len(results)} episodes; subjects {', '.join(dict.fromkeys(design['subject']))}; seeds "
             f"{', '.join(map(str, sorted(design['seed'].unique())))}; env ids "
             f"{', '.join(dict.fromkeys(design['env_id']))}; each protocol at its own stage; metrics "
             f"from bilateral_env/metrics.py. Episodes are paired with fuzzy's by {', '.join(PAIR_KEYS)}; "
             f"the verdict uses the two-sided Wilcoxon signed-rank test at {ALPHA} (scipy), the paired t-test "
             f"is shown beside it; with fewer than {MIN_PAIRS} pairs there is no verdict, as the test cannot "
             f"reach p < {ALPHA} (its smallest two-sided p is 2 / 2^n). SD: sample SD. Agents: "
             + (", ".join(f"`{a.label}` ({a.family}, `{a.model}`)" for a in agents) or "none") + ".",
             "## Verdicts\n\n" + "\n".join(verdict_lines(comparison))]
    for family in comparison.families:
        section = [f"## Family: {family}"]
        section += family_markdown(table, family)
        section += safety_markdown(results, family)
        if figures:
            section += learning_curves_markdown(results, agents, family, figures_dir)
            section += example_episodes_markdown(results, family, figures_dir, out_dir)
        parts.append("\n".join(section))
    return "\n\n".join(parts) + "\n"


def write_report(comparison: Comparison, agents: Sequence[Agent], out_dir: Path) -> Comparison:
    from benchmarks.reports.report import html_document
    from engine.atomic import atomic_write_bytes

    text = report_markdown(comparison, agents, out_dir)
    md_path = out_dir / "report.md"
    atomic_write_bytes(md_path, text.encode())
    atomic_write_bytes(out_dir / "results.csv", comparison.results.to_csv(index=False).encode())
    atomic_write_bytes(out_dir / "stats.csv", comparison.stats.to_csv(index=False).encode())
    html = html_document(text, "bilateral-rehab: learned vs fuzzy")
    html_path = None
    if html is not None:
        html_path = out_dir / "report.html"
        atomic_write_bytes(html_path, html.encode())
    return dataclasses.replace(comparison, markdown_path=md_path, html_path=html_path)


# ------------------------------------------------------------------------------------- compare

def resolve_families(agents: Sequence[Agent], families: Sequence[str] | None) -> tuple[str, ...]:
    """The requested families (default: the agents' own, in PAPER_FAMILIES order); each agent's must be one."""
    if families is None:
        families = [a.family for a in agents] or list(PAPER_FAMILIES)
    unknown = [f for f in families if f not in PAPER_FAMILIES]
    if unknown:
        raise BadInputError(f"unknown protocol family(ies) {unknown}; valid are {list(PAPER_FAMILIES)}")
    outside = [f"{a.run_dir} ({a.family})" for a in agents if a.family not in families]
    if outside:
        raise BadInputError(f"agent(s) {outside} are of a family not in --families {list(families)}")
    return tuple(f for f in PAPER_FAMILIES if f in families)


def agents_patient(agents: Sequence[Agent]) -> str:
    """The one patient the agents were trained on (the baselines run on it too); v0 without agents."""
    patients = sorted({a.patient for a in agents})
    if len(patients) > 1:
        raise BadInputError("agents of different patients cannot be compared in one run: "
                            + ", ".join(f"{a.run_dir} ({a.patient})" for a in agents))
    return patients[0] if patients else "v0"


def _check_agents(agents: Sequence[Agent], subjects: Sequence[str]) -> None:
    labels = [a.label for a in agents]
    clashes = sorted({lb for lb in labels if labels.count(lb) > 1 or lb in BASELINES})
    if clashes:
        raise BadInputError(f"agent run directory name(s) {clashes} clash with another agent or a baseline: "
                            "rename the run directory")
    for agent in agents:
        trained_on = sorted(set(subjects) & set(agent.trained_subjects))
        if trained_on:
            raise BadInputError(f"agent {agent.run_dir} was trained on subject(s) {trained_on}: they are not "
                                "held out")
        try:
            load_policy(agent.model)
        except (ValueError, FileNotFoundError, ImportError) as exc:
            raise BadInputError(f"agent {agent.run_dir}: {exc}") from exc


def compare(agent_dirs: Sequence[str | Path], families: Sequence[str] | None = None,
            seeds: Sequence[int] = DEFAULT_SEEDS, out_dir: str | Path = "results/compare", workers: int = 2, *,
            subjects: Sequence[str] = HELD_OUT_SUBJECTS, exercises: Sequence[str] | None = None,
            progress: bool = False, ray: str | None = None) -> Comparison:
    """Run the baselines and the agents through the runner, pair them with fuzzy and write the report.

    ``ray``: every evaluation's episodes as Ray tasks on one Ray session (engine/scaleout.py).
    ``exercises`` restricts every family to those exercises (smoke tests). Raises BadInputError before
    any episode runs when an agent, a family or the design is wrong.
    """
    import pandas as pd

    agents = [read_agent(d) for d in agent_dirs]
    patient = agents_patient(agents)
    families = resolve_families(agents, families)
    designs = {f: family_design(f, subjects, seeds, exercises, patient) for f in families}
    baseline_design = union_design([d.combos() for d in designs.values()], subjects, seeds, patient)
    _check_agents(agents, subjects)
    if workers < 1:
        raise BadInputError(f"workers must be at least 1, got {workers}")
    out_dir = Path(out_dir)
    runs = [(name, name, baseline_design) for name in BASELINES]
    runs += [(agent.label, str(agent.model), designs[agent.family]) for agent in agents]
    frames = []
    with ray_session(ray, workers) if ray is not None else contextlib.nullcontext():
        for label, spec, design in runs:
            frame = evaluate(spec, design, out_dir / "episodes" / label, workers, progress, ray=ray)
            frames.append(frame.assign(label=label, family=frame["protocol"].map(FAMILY_OF_PROTOCOL)))
    results = pd.concat(frames, ignore_index=True)
    table = stats_table(results)
    comparison = Comparison(results, table, verdicts(results, table, agents), families)
    return write_report(comparison, agents, out_dir)


# ------------------------------------------------------------------------------------- command line

def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--agents", nargs="+", required=True, help="run directories of bilateral-bench train")
    parser.add_argument("--families", nargs="+", default=None, choices=list(PAPER_FAMILIES),
                        help="protocol families (default: the agents' own)")
    add_seed_arguments(parser, default=DEFAULT_SEEDS)
    parser.add_argument("--subjects", nargs="+", default=list(HELD_OUT_SUBJECTS),
                        help="held-out subjects (default S8 S9 S10)")
    parser.add_argument("--exercises", nargs="+", default=None, choices=list(ALL_EXERCISES),
                        help="restrict each family to these exercises (default: all of the family's)")
    parser.add_argument("--out", default="results/compare", help="output folder (default results/compare)")
    parser.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_ray_argument(parser)


def main(args: argparse.Namespace) -> int:
    from engine.atomic import check_output_dir

    comparison = compare(args.agents, args.families, seeds_from_args(args), check_output_dir(args.out, "--out"),
                         args.workers, subjects=args.subjects, exercises=args.exercises,
                         progress=not args.no_progress, ray=args.ray)
    for verdict in comparison.verdicts:
        print(verdict.text)
    print(f"report: {comparison.markdown_path}")
    return 0
