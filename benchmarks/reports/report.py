"""``bilateral-bench report``: the simulated results beside paper 000's Tables 4-8 and 10.

Reads a results folder written by ``bilateral-bench evaluate`` (episodes.csv/parquet and series/) and
writes ``report.md``, ``report.html`` and ``figures/*.png``:

- Tables 4-8 laid out as the paper's: rows S1-S10, then Mean +- SD of the RMS and max abs of the
  master error, the M-S error and the deviation D; each subject's cell shows the paper's value in
  brackets, and below the means come the paper's Mean +- SD and the ratio sim / paper;
- how many of the 32 means of Tables 4-8 lie within a factor 2 of the paper's, the cells that miss
  and what is known about why (too high or low; protective stops in those episodes). The paper's
  subjects were healthy (Brunnstrom stage 7, paper_values.PAPER_STAGE): only episodes at that stage
  are compared; a cell simulated only at another stage (evaluate's default, each protocol's own stage)
  is shown with its stage and listed as not comparable, never counted;
- Table 10's Pearson correlations (engine.stats.pearson_table) beside the paper's;
- figures like 000 Figs. 7-10 (trajectories per axis, forces, gains) for one episode per protocol
  and exercise, and 004-style cyclograms (shoulder vs elbow flexion).

Several seeds of one subject are averaged into the subject's row. SDs are population SDs (ddof = 0),
as the paper's (benchmarks/reports/paper_values.py). When fewer than the ten subjects ran, each simulated mean
is compared with the mean of the paper's rows of the same subjects, not with the ten-subject Mean.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from benchmarks.reports.paper_values import (
    PAPER_STAGE,
    PAPER_TABLES,
    SUBJECTS,
    TABLE_10,
    TABLE_10_CRITERIA,
    TABLE_10_SOURCE,
    PaperTable,
)

FACTOR = 2.0  # the calibration target: a simulated mean within a factor 2 of the paper's (issue 4)
PAPER_EXERCISE = {"flexion": "flexion_extension", "abduction": "abduction_adduction", "square": "square"}
ENV_EXERCISE = {paper: env for env, paper in PAPER_EXERCISE.items()}
COLUMN_LABELS = {"master_rms_mm": "Master RMS", "ms_rms_mm": "M-S RMS", "deviation_rms_mm": "D RMS",
                 "master_max_mm": "Master max", "ms_max_mm": "M-S max", "deviation_max_mm": "D max"}
# The subject each of 000 Figs. 8-10 shows ("neither the best nor the worst"); Fig. 7 averages all.
FIGURE_SUBJECT = {"active": "S7", "self_mimic": "S5", "self_cooperative": "S5"}
EPISODE_SUMMARY_COLUMNS = ("score", "intention_master_rms_mm", "force_master_peak_n", "force_slave_peak_n",
                           "affected_speed_peak_m_s")


# ------------------------------------------------------------------------------------- tables 4-8

def table_episodes(frame, table: PaperTable, every_stage: bool = False):
    """The episodes behind ``table``: its protocol and exercise, the paper's subjects (another, P50M, has
    no row to compare with), at the paper's stage when any ran there, else at the stages that ran
    (``every_stage``: at every stage)."""
    exercise = ENV_EXERCISE[table.exercise]
    selected = frame[(frame["protocol"] == table.protocol) & (frame["exercise"] == exercise)
                     & frame["subject"].isin(SUBJECTS)]
    at_paper_stage = selected[selected["stage"] == PAPER_STAGE]
    return at_paper_stage if len(at_paper_stage) and not every_stage else selected


def table_rows(frame, table: PaperTable):
    """Per-subject values of ``table``'s columns (mean over seeds) of :func:`table_episodes`, rows in
    S1..S10 order."""
    per_subject = table_episodes(frame, table).groupby("subject")[list(table.columns)].mean()
    return per_subject.reindex([s for s in SUBJECTS if s in per_subject.index])


def simulated_stages(frame, table: PaperTable, every_stage: bool = False) -> tuple[int, ...]:
    """The Brunnstrom stages of :func:`table_episodes` (one, unless several stages but the paper's ran)."""
    return tuple(sorted(int(s) for s in table_episodes(frame, table, every_stage)["stage"].unique()))


def _stages_text(stages: tuple[int, ...]) -> str:
    return ", ".join(map(str, stages))


def paper_reference(table: PaperTable, column: str, subjects: list[str]) -> tuple[float, float]:
    """The paper's (mean, SD) to set beside a simulated mean over ``subjects``.

    All ten subjects: the reported Mean and +-SD rows. A subset: the mean and population SD of the
    paper's printed rows of those subjects. No subject: NaN.
    """
    if set(subjects) == set(SUBJECTS):
        return table.reported_mean(column), table.reported_sd(column)
    values = [table.rows[s][table.columns.index(column)] for s in subjects]
    if not values:
        return math.nan, math.nan
    mean = sum(values) / len(values)
    return mean, math.sqrt(sum((v - mean) ** 2 for v in values) / len(values))


def paper_comparison(frame):
    """One row per mean of Tables 4-8 (32 in all): simulated and paper mean +- SD, ratio, verdict.

    Columns: source, protocol, exercise, column, stages (simulated, as text), n_subjects, sim_mean,
    sim_sd, paper_mean, paper_sd, ratio (sim / paper), within (ratio in [1/FACTOR, FACTOR], and the
    stage the paper's), status ("within", "too high", "too low", "not comparable": simulated at
    another stage only, "not run"), episodes, stopped, stop_reasons.
    """
    import pandas as pd

    records = []
    for table in PAPER_TABLES.values():
        values = table_rows(frame, table)
        subjects = list(values.index)
        stops = _stops(frame, table)
        stages = simulated_stages(frame, table)
        comparable = stages == (PAPER_STAGE,)
        for column in table.columns:
            sim = values[column]
            paper_mean, paper_sd = paper_reference(table, column, subjects)
            sim_mean = float(sim.mean()) if len(sim) else math.nan
            ratio = sim_mean / paper_mean if len(sim) else math.nan
            records.append({"source": table.source, "protocol": table.protocol, "exercise": table.exercise,
                            "column": column, "stages": _stages_text(stages), "n_subjects": len(subjects),
                            "sim_mean": sim_mean, "sim_sd": float(sim.std(ddof=0)) if len(sim) else math.nan,
                            "paper_mean": paper_mean, "paper_sd": paper_sd, "ratio": ratio,
                            "within": comparable and _within(ratio),
                            "status": _status(ratio) if comparable or not stages else "not comparable", **stops})
    return pd.DataFrame(records)


def _within(ratio: float) -> bool:
    """``ratio`` in [1/FACTOR, FACTOR], the bounds included up to rounding."""
    return bool(ratio > 0 and abs(math.log(ratio)) <= math.log(FACTOR) + 1e-9)


def _status(ratio: float) -> str:
    if math.isnan(ratio):
        return "not run"
    if _within(ratio):
        return "within"
    return "too high" if ratio > 1 else "too low"


def _stops(frame, table: PaperTable) -> dict[str, Any]:
    """How many of the table's episodes ended by a protective stop, and the watchdog's reasons."""
    selected = table_episodes(frame, table)
    stopped = selected[selected["safety_stops"] > 0]
    reasons = sorted({str(r).split(" ")[0] for r in stopped["safety_stop_reason"]})
    return {"episodes": len(selected), "stopped": len(stopped), "stop_reasons": ", ".join(reasons)}


@dataclass(frozen=True)
class Factor2Summary:
    n_within: int
    n_total: int          # the 32 means of Tables 4-8
    n_compared: int       # those simulated at the paper's stage
    n_not_comparable: int  # those simulated at another stage only
    misses: Any           # the comparison rows not within the factor, whatever the reason (DataFrame)

    def line(self) -> str:
        """The summary in one line, for the command line."""
        other = (f"; {self.n_not_comparable} simulated at another stage only, not comparable"
                 if self.n_not_comparable else "")
        return (f"{self.n_within} of {self.n_total} means of Tables 4-8 within a factor {FACTOR:g} of paper "
                f"000's ({self.n_compared} compared at the paper's stage {PAPER_STAGE}{other})")


def factor2_summary(comparison) -> Factor2Summary:
    status = comparison["status"]
    return Factor2Summary(int(comparison["within"].sum()), len(comparison),
                          int((~status.isin(["not run", "not comparable"])).sum()),
                          int((status == "not comparable").sum()), comparison[~comparison["within"]])


def _fmt(value: float, digits: int = 2) -> str:
    return "–" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.{digits}f}"


def table_markdown(frame, table: PaperTable, comparison) -> str:
    """One of Tables 4-8: subject rows "sim (paper)", Mean +- SD, the paper's Mean +- SD, the ratio."""
    values = table_rows(frame, table)
    rows = comparison[comparison["source"] == table.source].set_index("column")
    header = ["Subject", *(COLUMN_LABELS[c] for c in table.columns)]
    title = f"### {table.source}: {table.protocol.replace('_', '-')}, {table.exercise.replace('_', '/')} (mm)"
    if values.empty:
        return f"{title}\n\nNot run."
    lines = [title, "", _stage_note(frame, table), "",
             "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for subject in values.index:
        cells = [f"{_fmt(values.at[subject, c])} ({_fmt(table.rows[subject][table.columns.index(c)])})"
                 for c in table.columns]
        lines.append(f"| {subject} | " + " | ".join(cells) + " |")
    summary_rows = (("**Mean ± SD (sim)**", lambda r: f"{_fmt(r.sim_mean)} ± {_fmt(r.sim_sd)}"),
                    (_paper_label(list(values.index)), lambda r: f"{_fmt(r.paper_mean)} ± {_fmt(r.paper_sd)}"),
                    ("**sim / paper**", lambda r: _ratio_cell(r.ratio, r.within, r.status)))
    for label, cell in summary_rows:
        lines.append(f"| {label} | " + " | ".join(cell(rows.loc[c]) for c in table.columns) + " |")
    return "\n".join(lines)


def _paper_label(subjects: list[str]) -> str:
    if set(subjects) == set(SUBJECTS):
        return "Mean ± SD (paper)"
    return f"Mean ± SD (paper rows {', '.join(subjects)})" if subjects else "Mean ± SD (paper)"


def _ratio_cell(ratio: float, within: bool, status: str) -> str:
    if status == "not comparable":
        return f"{_fmt(ratio)} (not comparable)"
    return _fmt(ratio) if within or math.isnan(ratio) else f"**{_fmt(ratio)}** ✗"


def _stage_note(frame, table: PaperTable) -> str:
    """The Brunnstrom stage of the simulated values, whether it is the paper's, and what was left out."""
    stages = simulated_stages(frame, table)
    if stages != (PAPER_STAGE,):
        return (f"Simulated at Brunnstrom stage {_stages_text(stages)}, not the paper's {PAPER_STAGE} (healthy "
                "subjects): shown, not comparable with the paper's values.")
    left_out = tuple(s for s in simulated_stages(frame, table, every_stage=True) if s != PAPER_STAGE)
    return (f"Simulated at Brunnstrom stage {PAPER_STAGE}, as the paper's healthy subjects"
            + (f"; the episodes at stage {_stages_text(left_out)} are left out." if left_out else "."))


def factor2_markdown(summary: Factor2Summary) -> str:
    lines = [f"**{summary.n_within} of the {summary.n_total} means of Tables 4-8 lie within a factor "
             f"{FACTOR:g} of the paper's** ({summary.n_compared} compared: those simulated at Brunnstrom stage "
             f"{PAPER_STAGE}, as the paper's healthy subjects (000 III.A); target: at least 26 of 32)."]
    other = summary.misses[summary.misses["status"] == "not comparable"]
    if len(other):
        tables = other.groupby(["source", "stages"], sort=False).size()
        lines += ["", f"Not comparable, simulated at another stage than {PAPER_STAGE} only: "
                  + "; ".join(f"{source} (stage {stages}, {n} means)" for (source, stages), n in tables.items())
                  + ". Run them at the paper's stage (`evaluate --stage 7`, as `reproduce` does) to compare."]
    not_run = summary.misses[summary.misses["status"] == "not run"]
    if len(not_run):
        counts = not_run.groupby("source", sort=False).size()
        lines += ["", "Not run: " + "; ".join(f"{source} ({n} means)" for source, n in counts.items()) + "."]
    missed = summary.misses[~summary.misses["status"].isin(["not run", "not comparable"])]
    if len(missed):
        lines += ["", "Cells that miss:", ""]
        for r in missed.itertuples():
            why = f"{r.status}: sim {_fmt(r.sim_mean)} vs paper {_fmt(r.paper_mean)}, ratio {_fmt(r.ratio)}"
            if r.stopped:
                why += f"; {r.stopped} of {r.episodes} episodes ended by a protective stop ({r.stop_reasons})"
            lines.append(f"- {r.source}, {COLUMN_LABELS[r.column]}: {why}")
    return "\n".join(lines)


# ------------------------------------------------------------------------------------- table 10

def table10_pearson(frame) -> dict[str, Any]:
    """Per exercise, Table 10's Pearson table of the simulated subjects, or why it cannot be computed."""
    from engine.stats import pearson_table

    out: dict[str, Any] = {}
    for exercise, source in TABLE_10_SOURCE.items():
        values = table_rows(frame, source)[list(TABLE_10_CRITERIA)]
        if values.empty:
            out[exercise] = "not run"
            continue
        try:
            out[exercise] = pearson_table(values, TABLE_10_CRITERIA)
        except ValueError as exc:
            out[exercise] = f"not computed: {exc}"
    return out


def table10_markdown(frame) -> str:
    """Table 10 for each exercise: simulated r (p) beside the paper's r."""
    blocks = ["## 000 Table 10: Pearson correlations between the criteria (active protocol)", "",
              "Each cell: simulated r (two-sided p), then the paper's r. The paper gives no p-values."]
    labels = [COLUMN_LABELS[c] for c in TABLE_10_CRITERIA]
    for exercise, result in table10_pearson(frame).items():
        blocks += ["", f"### {exercise.replace('_', '/')}", ""]
        if not isinstance(result, str) or result != "not run":
            blocks += [_stage_note(frame, TABLE_10_SOURCE[exercise]), ""]
        if isinstance(result, str):
            blocks.append(result)
            continue
        blocks += ["| | " + " | ".join(labels) + " |", "|" + "---|" * (len(labels) + 1)]
        for i, row_label in enumerate(labels):
            cells = [f"{_fmt(result.r[i, j])}" + ("" if i == j else f" (p {_fmt(result.p[i, j], 3)})")
                     + f" · paper {_fmt(TABLE_10[exercise][i][j])}" for j in range(len(labels))]
            blocks.append(f"| {row_label} | " + " | ".join(cells) + " |")
    return "\n".join(blocks)


# ------------------------------------------------------------------------------------- episodes

def episodes_markdown(frame) -> str:
    """Per env id: episodes, protective stops and the means of a few measures beyond the paper."""
    grouped = frame.groupby("env_id", sort=False)
    header = ["env id", "episodes", "protective stops", *EPISODE_SUMMARY_COLUMNS]
    lines = ["## Episodes", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for env_id, group in grouped:
        means = [_fmt(float(group[c].mean()), 3) for c in EPISODE_SUMMARY_COLUMNS]
        lines.append(f"| {env_id} | {len(group)} | {int(group['safety_stops'].sum())} | " + " | ".join(means) + " |")
    return "\n".join(lines)


# ------------------------------------------------------------------------------------- figures

def example_episodes(frame) -> dict[tuple[str, str], Any]:
    """One episode per (protocol, exercise): the subject of 000 Figs. 8-10 if it ran, else the first."""
    out = {}
    order = {s: i for i, s in enumerate(SUBJECTS)}
    for (protocol, exercise), group in frame.groupby(["protocol", "exercise"], sort=False):
        preferred = group[group["subject"] == FIGURE_SUBJECT.get(protocol)]
        candidates = preferred if len(preferred) else group
        ranked = candidates.assign(_order=candidates["subject"].map(order).fillna(len(order)))
        out[(protocol, exercise)] = ranked.sort_values(["_order", "seed"]).iloc[0]
    return out


def _image(fig, figures_dir: Path, name: str, alt: str) -> str:
    """Save ``fig`` as figures_dir/name.png; the Markdown image link, relative to the report."""
    from benchmarks.reports.plots import save_figure

    path = save_figure(fig, figures_dir / f"{name}.png")
    return f"![{alt}]({figures_dir.name}/{path.name})"


def figures_markdown(frame, results_dir: Path, figures_dir: Path) -> str:
    from benchmarks.reports import plots
    from benchmarks.runner import load_series, series_path

    lines = ["## Figures (as 000 Figs. 7-10; cyclograms as 004 Fig. 6)"]
    cyclogram_series = {}
    episode_figures = (("trajectories", plots.trajectories_figure), ("forces", plots.forces_figure),
                       ("gains", plots.gains_figure))
    for (protocol, exercise), row in example_episodes(frame).items():
        title = f"{protocol}, {exercise}: {row['subject']}, stage {row['stage']}, seed {row['seed']}"
        if not series_path(results_dir, row["hash"]).is_file():
            lines += ["", f"{title}: time series missing, no figure."]
            continue
        series = load_series(results_dir, row["hash"])
        patient = {"subject": row["subject"], "stage": int(row["stage"])}
        cyclogram_series[f"{protocol}, {exercise}: {plots.patient_label(**patient)}"] = series
        lines += ["", f"### {title}", ""]
        lines += [_image(make(series, f"{kind}: {protocol}, {exercise}, seed {row['seed']}", **patient), figures_dir,
                         f"{kind}_{protocol}_{exercise}", f"{kind} {title}") for kind, make in episode_figures]
    if cyclogram_series:
        fig = plots.cyclograms_figure(cyclogram_series, "shoulder vs elbow flexion (as 004 Fig. 6)")
        lines += ["", "### Cyclograms", "", _image(fig, figures_dir, "cyclograms", "cyclograms")]
    return "\n".join(lines)


def ordered_subjects(subjects) -> list[str]:
    """Subject ids in 000 Table 3's order (S1 .. S10), any others after them by name."""
    order = {s: i for i, s in enumerate(SUBJECTS)}
    return sorted(set(subjects), key=lambda s: (order.get(s, len(order)), s))


def patients_of(frame) -> str:
    """The subjects and each protocol's Brunnstrom stage(s) that a results table holds: two title lines."""
    subjects = ordered_subjects(frame["subject"].unique())
    stages = "; ".join(f"{protocol} {', '.join(map(str, sorted(group['stage'].unique())))}"
                       for protocol, group in frame.groupby("protocol", sort=False))
    return f"subjects {', '.join(subjects)}\nBrunnstrom stage: {stages}"


def comparison_figure_markdown(comparison, frame, figures_dir: Path) -> str:
    from benchmarks.reports import plots

    labels = [f"T{source.removeprefix('000 Table ')} {COLUMN_LABELS[column]}"
              for source, column in zip(comparison["source"], comparison["column"])]
    fig = plots.sim_vs_paper_figure(comparison["sim_mean"].to_numpy(), comparison["paper_mean"].to_numpy(), labels,
                                    f"Tables 4-8 means: simulation vs paper 000\n{patients_of(frame)}")
    return _image(fig, figures_dir, "sim_vs_paper", "sim vs paper")


# ------------------------------------------------------------------------------------- the report

@dataclass(frozen=True)
class Report:
    markdown_path: Path
    html_path: Path | None
    factor2: Factor2Summary


def report_markdown(frame, results_dir: Path, out_dir: Path) -> tuple[str, Factor2Summary]:
    """The whole report as Markdown (figures written under out_dir/figures) and its factor-2 summary."""
    comparison = paper_comparison(frame)
    summary = factor2_summary(comparison)
    figures_dir = out_dir / "figures"
    policies = ", ".join(sorted(map(str, frame["policy"].unique())))
    parts = [f"# Simulation beside paper 000 — policy {policies}",
             f"{len(frame)} episodes from `{results_dir}`. Errors are RMS and max abs over the episode of "
             "the per-sample Euclidean 3-D error, in mm (bilateral_env/metrics.py). Subject cells: "
             "simulated value (paper's value).",
             "## Tables 4-8 against the paper", factor2_markdown(summary),
             comparison_figure_markdown(comparison, frame, figures_dir)]
    parts += [table_markdown(frame, table, comparison) for table in PAPER_TABLES.values()]
    parts += [table10_markdown(frame), episodes_markdown(frame), figures_markdown(frame, results_dir, figures_dir)]
    return "\n\n".join(parts) + "\n", summary


def html_document(markdown_text: str, title: str) -> str | None:
    """The Markdown as a standalone HTML page, or None when the markdown package is not installed."""
    try:
        import markdown
    except ImportError:
        return None
    body = markdown.markdown(markdown_text, extensions=["tables"])
    style = ("body{font-family:sans-serif;max-width:1100px;margin:auto} table{border-collapse:collapse}"
             "td,th{border:1px solid #ccc;padding:2px 6px;font-size:90%} img{max-width:100%}")
    return f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{title}</title><style>{style}</style>" \
           f"</head><body>{body}</body></html>"


def write_report(results_dir: str | Path, out_dir: str | Path) -> Report:
    """Write report.md (and report.html) with its figures; return the paths and the factor-2 summary."""
    from benchmarks.runner import load_results
    from engine.atomic import atomic_write_bytes

    results_dir, out_dir = Path(results_dir), Path(out_dir)
    frame = load_results(results_dir)
    text, summary = report_markdown(frame, results_dir, out_dir)
    md_path = out_dir / "report.md"
    atomic_write_bytes(md_path, text.encode())
    html = html_document(text, "bilateral-rehab report")
    html_path = None
    if html is not None:
        html_path = out_dir / "report.html"
        atomic_write_bytes(html_path, html.encode())
    return Report(md_path, html_path, summary)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--results", required=True, help="a results folder of `bilateral-bench evaluate`")
    parser.add_argument("--out", default=None, help="report folder (default <results>/report)")


def main(args: argparse.Namespace) -> int:
    from engine.atomic import check_output_dir

    out_dir = check_output_dir(args.out or Path(args.results) / "report", "--out")
    report = write_report(args.results, out_dir)
    print(f"report -> {report.markdown_path}; {report.factor2.line()}")
    return 0
