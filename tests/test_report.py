"""The report on synthetic results tables with known answers: paper values, ratios, factor 2, Table 10."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from benchmarks import runner
from benchmarks.reports import report
from benchmarks.reports.paper_values import PAPER_STAGE, SUBJECTS, TABLE_4, TABLE_5, TABLE_6, TABLE_7
from bilateral_env import ENV_IDS
from engine.atomic import atomic_write_bytes

ENV_ID_OF = {combo: env_id for env_id, combo in ENV_IDS.items()}
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def synthetic_frame(tables_and_values: list, subjects=SUBJECTS, stopped: set = frozenset(),
                    stage: int = PAPER_STAGE) -> pd.DataFrame:
    """A results table: per (PaperTable, fn) pair one episode per subject at ``stage``, columns valued
    fn(table, subject, col)."""
    rows = []
    for table, value in tables_and_values:
        exercise = report.ENV_EXERCISE[table.exercise]
        for i, subject in enumerate(subjects):
            row = {"hash": f"{table.protocol[:3]}{exercise[:3]}{i:02d}", "policy": "fuzzy", "policy_sha256": "",
                   "env_id": ENV_ID_OF[(table.protocol, exercise)], "protocol": table.protocol,
                   "exercise": exercise, "subject": subject, "stage": stage, "master": "ur10", "seed": 0,
                   "safety_stops": int(subject in stopped),
                   "safety_stop_reason": "handle_speed (0.3) at substep 4" if subject in stopped else None}
            row |= {c: value(table, subject, c) for c in table.columns}
            row |= dict.fromkeys(report.EPISODE_SUMMARY_COLUMNS, 0.5)
            rows.append(row)
    return pd.DataFrame(rows)


def constant(factor):
    """Every subject at ``factor`` times the paper's reported mean: the simulated mean is exactly that."""
    return lambda table, subject, column: factor * table.reported_mean(column)


def paper_row_times(factor):
    return lambda table, subject, column: factor * table.rows[subject][table.columns.index(column)]


def test_ratio_is_sim_mean_over_the_reported_mean_for_ten_subjects():
    comparison = report.paper_comparison(synthetic_frame([(TABLE_6, constant(3.0))]))
    rows = comparison[comparison["source"] == "000 Table 6"].set_index("column")
    assert rows.loc["deviation_max_mm", "paper_mean"] == 43.13  # 000 Table 6's Mean of D max
    assert rows.loc["deviation_max_mm", "sim_mean"] == pytest.approx(3 * 43.13)
    assert rows.loc["deviation_max_mm", "sim_sd"] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(rows["ratio"], 3.0)
    assert set(rows["status"]) == {"too high"}
    assert not rows["within"].any()


def test_a_subset_of_subjects_is_compared_with_the_paper_rows_of_the_same_subjects():
    subjects = ("S1", "S5")
    comparison = report.paper_comparison(synthetic_frame([(TABLE_7, paper_row_times(0.4))], subjects=subjects))
    row = comparison[(comparison["source"] == "000 Table 7") & (comparison["column"] == "ms_rms_mm")].iloc[0]
    assert row["paper_mean"] == pytest.approx((0.74 + 1.22) / 2)  # 000 Table 7, M-S RMS of S1 and S5
    assert row["paper_sd"] == pytest.approx(abs(0.74 - 1.22) / 2)  # population SD of two values
    assert row["ratio"] == pytest.approx(0.4)
    assert row["status"] == "too low"


def test_factor2_count_and_the_cells_that_miss():
    frame = synthetic_frame([(TABLE_4, constant(1.5)), (TABLE_5, constant(3.0))], stopped={"S3"})
    summary = report.factor2_summary(report.paper_comparison(frame))
    assert (summary.n_within, summary.n_total, summary.n_compared) == (6, 32, 12)
    missed = summary.misses[summary.misses["status"] != "not run"]
    assert set(missed["source"]) == {"000 Table 5"} and len(missed) == 6
    text = report.factor2_markdown(summary)
    assert "6 of the 32 means" in text
    assert "000 Table 5, D max: too high: sim 7.59 vs paper 2.53, ratio 3.00" in text
    assert "1 of 10 episodes ended by a protective stop (handle_speed)" in text
    assert "Not run: 000 Table 6 (6 means); 000 Table 7 (6 means)" in text


def test_only_cells_simulated_at_the_papers_stage_are_counted_the_others_are_listed_with_their_stage():
    frame = pd.concat([synthetic_frame([(TABLE_4, constant(1.0))], stage=5),   # passive's own stage
                       synthetic_frame([(TABLE_6, constant(1.0))])])
    comparison = report.paper_comparison(frame)
    table4 = comparison[comparison["source"] == "000 Table 4"]
    assert set(table4["status"]) == {"not comparable"} and not table4["within"].any()
    assert set(table4["stages"]) == {"5"}
    np.testing.assert_allclose(table4["ratio"], 1.0)  # within the factor, yet not counted
    summary = report.factor2_summary(comparison)
    assert (summary.n_within, summary.n_compared, summary.n_not_comparable) == (6, 6, 6)
    assert summary.line() == ("6 of 32 means of Tables 4-8 within a factor 2 of paper 000's (6 compared at the "
                              "paper's stage 7; 6 simulated at another stage only, not comparable)")
    text = report.factor2_markdown(summary)
    assert "Not comparable, simulated at another stage than 7 only: 000 Table 4 (stage 5, 6 means)" in text
    assert "Cells that miss" not in text
    table = report.table_markdown(frame, TABLE_4, comparison)
    assert "Simulated at Brunnstrom stage 5, not the paper's 7 (healthy subjects)" in table
    assert "1.00 (not comparable)" in table
    assert "Simulated at Brunnstrom stage 7, as the paper's healthy subjects." in \
        report.table_markdown(frame, TABLE_6, comparison)


def test_with_several_stages_only_the_papers_is_compared_and_the_others_are_named():
    frame = pd.concat([synthetic_frame([(TABLE_4, constant(1.0))]),
                       synthetic_frame([(TABLE_4, constant(10.0))], stage=6)])
    comparison = report.paper_comparison(frame)
    table4 = comparison[comparison["source"] == "000 Table 4"]
    np.testing.assert_allclose(table4["ratio"], 1.0)  # the stage-6 episodes, 10 x the paper, left out
    assert table4["within"].all() and set(table4["stages"]) == {"7"}
    assert "the episodes at stage 6 are left out" in report.table_markdown(frame, TABLE_4, comparison)


def test_ratio_at_exactly_the_factor_counts_as_within():
    comparison = report.paper_comparison(synthetic_frame([(TABLE_4, constant(2.0))]))
    assert comparison[comparison["source"] == "000 Table 4"]["within"].all()


def test_table_shows_the_paper_value_beside_each_subject_and_mean_with_the_ratio():
    frame = synthetic_frame([(TABLE_4, paper_row_times(1.0))])
    comparison = report.paper_comparison(frame)
    text = report.table_markdown(frame, TABLE_4, comparison)
    assert "| S7 | 0.28 (0.28) | 0.38 (0.38) | 0.88 (0.88) | 1.82 (1.82) | 2.00 (2.00) | 2.00 (2.00) |" in text
    assert "| Mean ± SD (paper) | 0.35 ± 0.04 | 0.49 ± 0.04 | 1.12 ± 0.14 |" in text  # 000 Table 4's Mean, SD
    ratio_line = next(line for line in text.splitlines() if line.startswith("| **sim / paper**"))
    # The printed rows' mean over the reported (rounded) Mean: 0.348 / 0.35 for Master RMS.
    assert ratio_line.split(" | ")[1] == f"{np.mean(TABLE_4.column('master_rms_mm')) / 0.35:.2f}"


def test_table10_block_shows_r_equal_1_for_perfectly_correlated_data():
    x = np.linspace(0.2, 2.0, 10)
    linear = {"master_rms_mm": x, "ms_rms_mm": 2 * x + 0.1, "deviation_rms_mm": 5 * x + 3}

    def perfectly_correlated(table, subject, column):
        return float(linear[column][SUBJECTS.index(subject)]) if column in linear else 1.0

    frame = synthetic_frame([(TABLE_6, perfectly_correlated), (TABLE_7, paper_row_times(1.0))])
    result = report.table10_pearson(frame)
    np.testing.assert_allclose(result["flexion_extension"].r, np.ones((3, 3)), atol=1e-12)
    # Table 10 is Pearson's r of Table 7's RMS rows (paper_values): the paper's own rows give its 0.93.
    assert result["abduction_adduction"].at("master_rms_mm", "ms_rms_mm")[0] == pytest.approx(0.93, abs=0.005)
    text = report.table10_markdown(frame)
    flexion = text.split("### abduction/adduction")[0]
    assert "| Master RMS | 1.00 · paper 1.00 | 1.00 (p 0.000) · paper 0.99 | 1.00 (p 0.000) · paper 0.97 |" in flexion


def test_table10_with_too_few_subjects_says_why():
    frame = synthetic_frame([(TABLE_6, paper_row_times(1.0))], subjects=("S1", "S2"))
    assert report.table10_pearson(frame)["flexion_extension"] == \
        "not computed: need at least 3 subjects for a correlation, got 2"
    assert report.table10_pearson(frame)["abduction_adduction"] == "not run"


def synthetic_series(n: int = 50, has_reference: bool = True) -> dict[str, np.ndarray]:
    t = np.arange(n) * 0.1
    path = np.stack([0.3 + 0.01 * np.sin(t), -0.2 + 0.0 * t, 0.01 * np.cos(t)], axis=1)
    series = {"t": t, "desired": path, "master": path + 1e-4, "slave_mapped": path - 1e-4,
              "force": np.ones((n, 2, 3)), "force_measured": np.ones((n, 2, 3)),
              "damping": np.full((n, 2, 3), 40.0), "stiffness": np.full((n, 2, 3), 200.0),
              "arm_q": np.tile(np.linspace(0, 1, 7), (n, 2, 1)) * np.sin(t)[:, None, None]}
    if has_reference:
        series["reference"] = path
    return series


def test_write_report_writes_markdown_html_and_figures(tmp_path):
    frame = synthetic_frame([(TABLE_6, paper_row_times(1.5))])
    example = frame[frame["subject"] == "S7"].iloc[0]  # the subject of 000 Figs. 8-9
    atomic_write_bytes(runner.series_path(tmp_path, example["hash"]), runner.series_bytes(synthetic_series()))
    runner.write_tables(frame, tmp_path)
    result = report.write_report(tmp_path, tmp_path / "report")
    text = result.markdown_path.read_text()
    assert "### active, flexion: S7, stage 7, seed 0" in text
    assert "| S7 | 1.05 (0.70) |" in text  # 1.5 x 000 Table 6's S7 master RMS, beside the paper's
    assert result.factor2.n_within == 6 and result.factor2.n_compared == 6
    assert "<table>" in result.html_path.read_text()
    for name in ("trajectories_active_flexion", "forces_active_flexion", "gains_active_flexion", "cyclograms",
                 "sim_vs_paper"):
        png = tmp_path / "report" / "figures" / f"{name}.png"
        assert png.read_bytes()[:8] == PNG_MAGIC, name
        assert f"(figures/{name}.png)" in text


def test_example_episode_prefers_the_papers_figure_subject_else_the_first():
    frame = synthetic_frame([(TABLE_6, constant(1.0))], subjects=("S2", "S7", "S9"))
    frame = pd.concat([frame, synthetic_frame([(TABLE_4, constant(1.0))], subjects=("S9", "S3"))])
    chosen = report.example_episodes(frame)
    assert chosen[("active", "flexion")]["subject"] == "S7"  # 000 Figs. 8-9 show subject 7
    assert chosen[("passive", "flexion")]["subject"] == "S3"  # no paper subject: the first in S1..S10 order


def test_report_cli_without_results_names_the_missing_table(tmp_path, capsys):
    from benchmarks import cli

    assert cli.main(["report", "--results", str(tmp_path / "none"), "--out", str(tmp_path / "r")]) == 2
    assert "no episodes.csv" in capsys.readouterr().err


# ------------------------------------------------------------------------------------- figures (issue 14)
def figure_texts(fig) -> list[str]:
    """Every legend entry, legend title and (sup)title of a figure."""
    legends = [*fig.legends, *(ax.get_legend() for ax in fig.axes if ax.get_legend() is not None)]
    texts = [t.get_text() for legend in legends for t in [*legend.get_texts(), legend.get_title()]]
    return texts + [fig.get_suptitle()] + [ax.get_title() for ax in fig.axes]


def test_trajectories_name_rt_dt_and_the_frame_and_do_not_magnify_noise():
    from benchmarks.reports import plots

    series = synthetic_series()
    series["master"] = series["master"] + np.array([0.1, 0.0, 0.0]) * np.linspace(0, 1, 50)[:, None]  # X: 100 mm
    series["slave_mapped"][:, 1] += 0.003 * np.sin(np.arange(50))   # Y: 6 mm of noise about a constant
    fig = plots.trajectories_figure(series, "trajectories: active, flexion, seed 0", subject="S7", stage=6)
    texts = figure_texts(fig)
    assert "RT: reference trajectory" in texts
    assert "DT: desired trajectory, RT + dp master + dp slave (000 eq. 7)" in texts
    assert any(t.startswith("patient frame: origin between the shoulders, x forward") for t in texts)
    assert "subject S7, Brunnstrom stage 6" in fig.get_suptitle()
    spans = [np.diff(ax.get_ylim())[0] for ax in fig.axes]
    assert min(spans) >= plots.MIN_SPAN_MM
    assert spans[1] == pytest.approx(plots.MIN_SPAN_MM)   # the noisy Y panel is widened to the minimum,
    assert 100 < spans[0] < 120                           # a moving axis keeps its own scale


def test_gains_show_nominal_and_range_lines_with_a_legend_on_each_panel():
    from benchmarks.reports import plots
    from bilateral_env.admittance import AdmittanceConfig

    cfg = AdmittanceConfig.load()
    fig = plots.gains_figure(synthetic_series(), "gains: active, flexion, seed 0", subject="S7", stage=6)
    for ax, (symbol, nominal, (lo, hi)) in zip(fig.axes, [("B", cfg.damping_nominal, cfg.damping_range),
                                                          ("B", cfg.damping_nominal, cfg.damping_range),
                                                          ("K", cfg.stiffness_nominal, cfg.stiffness_range),
                                                          ("K", cfg.stiffness_nominal, cfg.stiffness_range)]):
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert labels == ["x", "y", "z", f"{symbol}0 = {nominal:g} (nominal, start)", f"action's range {lo:g}-{hi:g}"]
        levels = {line.get_ydata()[0] for line in ax.get_lines()[3:]}   # the horizontal lines after x, y, z
        assert levels == {nominal, lo, hi}
    assert "subject S7, Brunnstrom stage 6" in fig.get_suptitle()


def test_gains_of_a_self_protocol_say_that_k_has_no_effect():
    from benchmarks.reports import plots

    series = synthetic_series(has_reference=False)
    series["stiffness"][:] = 0.0
    fig = plots.gains_figure(series, "gains: self_mimic, square, seed 0", subject="S5", stage=7)
    k_panels = [ax for ax in fig.axes if ax.get_ylabel() == "K (N/m)"]
    assert len(k_panels) == 2
    for ax in k_panels:
        assert [t.get_text() for t in ax.texts] == ["K = 0: no effect without a reference (self protocols)"]


def test_cyclogram_legend_explains_the_start_marker_at_the_first_sample():
    from benchmarks.reports import plots

    series = synthetic_series()
    fig = plots.cyclograms_figure({"active, flexion: subject S7, Brunnstrom stage 6": series}, "cyclograms")
    ax = fig.axes[0]
    assert "start (t = 0 s)" in [t.get_text() for t in ax.get_legend().get_texts()]
    diamonds = [line for line in ax.get_lines() if line.get_marker() == "D" and len(line.get_xdata())]
    first = series["arm_q"][0, :, [plots.SHOULDER_FLEXION, plots.ELBOW_FLEXION]].T * 180 / np.pi
    np.testing.assert_allclose([(d.get_xdata()[0], d.get_ydata()[0]) for d in diamonds], first)
    assert ax.get_title() == "active, flexion: subject S7, Brunnstrom stage 6"


def test_sim_vs_paper_labels_do_not_overlap_and_name_the_patients():
    from benchmarks.reports import plots

    frame = synthetic_frame([(TABLE_4, constant(1.5)), (TABLE_6, constant(0.8)), (TABLE_7, constant(1.0))])
    comparison = report.paper_comparison(frame)
    labels = [f"{s} {c}" for s, c in zip(comparison["source"], comparison["column"])]
    title = f"Tables 4-8 means: simulation vs paper 000\n{report.patients_of(frame)}"
    fig = plots.sim_vs_paper_figure(comparison["sim_mean"], comparison["paper_mean"], labels, title)
    fig.draw_without_rendering()
    ticks = fig.axes[0].get_yticklabels()
    assert len(ticks) == len(comparison) == 32
    for labels_of_an_axis in (ticks, fig.axes[0].get_xticklabels()):
        boxes = [t.get_window_extent() for t in labels_of_an_axis]
        assert not [(a, b) for i, a in enumerate(boxes) for b in boxes[i + 1:] if a.overlaps(b)]
    title = fig._suptitle.get_window_extent()
    assert fig.bbox.x0 <= title.x0 and title.x1 <= fig.bbox.x1   # the title fits across the figure
    not_run = comparison["status"] == "not run"   # Tables 5 and 8: not in the frame
    assert [t.get_text().endswith("(not run)") for t in ticks] == list(not_run) and not_run.any()
    assert report.patients_of(frame) == ("subjects S1, S2, S3, S4, S5, S6, S7, S8, S9, S10\nBrunnstrom stage: "
                                         "passive 7; active 7")
