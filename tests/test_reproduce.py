"""``bilateral-bench reproduce``: paper 000's design, and a report holding its tables."""

from __future__ import annotations

import pandas as pd
import pytest

from benchmarks import cli, episodes, runner
from benchmarks.reports import report
from benchmarks.reports.paper_values import PAPER_TABLES, SUBJECTS
from benchmarks.reports.report import ENV_EXERCISE
from benchmarks.reproduce import PAPER_DESIGN, QUICK_DESIGN

PAPER_COMBOS = {(table.protocol, ENV_EXERCISE[table.exercise]) for table in PAPER_TABLES.values()}
SHORT_STEPS = 6


def test_paper_design_is_000s_subjects_protocols_and_exercises_at_the_healthy_stage():
    assert PAPER_DESIGN.subjects == SUBJECTS == tuple(f"S{i}" for i in range(1, 11))  # 000 Table 3
    assert set(PAPER_DESIGN.combos()) == PAPER_COMBOS  # Tables 4-8: every protocol and exercise
    assert PAPER_DESIGN.stage == 7 and PAPER_DESIGN.seeds == (0,)  # healthy subjects (000 III.A)
    runner.validate_design(PAPER_DESIGN)


def test_quick_design_keeps_every_table_and_its_episodes_are_reused_by_the_full_run():
    assert set(QUICK_DESIGN.combos()) == PAPER_COMBOS and QUICK_DESIGN.subjects == ("S1", "S5")
    assert (QUICK_DESIGN.stage, QUICK_DESIGN.seeds, QUICK_DESIGN.master) == (7, (0,), PAPER_DESIGN.master)
    quick = set(runner.episode_configs("fuzzy", QUICK_DESIGN))
    assert len(quick) == 12 and quick < set(runner.episode_configs("fuzzy", PAPER_DESIGN))


@pytest.fixture
def short_episodes(monkeypatch):
    """Every episode cut to its first steps, so that the whole quick design runs in seconds."""
    run = episodes.run_episode

    def short(env_id, policy, seed, **env_kwargs):
        return run(env_id, policy, seed, max_episode_steps=SHORT_STEPS, **env_kwargs)

    monkeypatch.setattr(episodes, "run_episode", short)


def check_quick_report(out, stdout: str) -> None:
    frame = runner.load_results(out)
    assert sorted(zip(frame["subject"], frame["protocol"], frame["exercise"])) == sorted(
        (s, p, e) for s in ("S1", "S5") for p, e in PAPER_COMBOS)
    assert set(frame["stage"]) == {7} and set(frame["policy"]) == {"fuzzy"}
    text = (out / "report" / "report.md").read_text()
    for table in PAPER_TABLES.values():
        block = text.split(f"### {table.source}:")[1].split("###")[0]
        row = frame[(frame["subject"] == "S5") & (frame["protocol"] == table.protocol)
                    & (frame["exercise"] == ENV_EXERCISE[table.exercise])].iloc[0]
        column = table.columns[0]
        paper = table.rows["S5"][0]
        # the stored metric beside the paper's
        assert f"| S5 | {row[column]:.2f} ({paper:.2f}) |" in block, table.source
        assert "Mean ± SD (paper rows S1, S5)" in block
    assert "## 000 Table 10" in text
    assert "of 32 means of Tables 4-8 within a factor 2 of paper 000's (32 compared at the paper's stage 7)" in stdout


def test_quick_reproduce_writes_the_tables_of_its_episodes(tmp_path, short_episodes, capsys, monkeypatch):
    # The per-episode figures take most of the report's time; tests/test_report.py checks them.
    monkeypatch.setattr(report, "figures_markdown", lambda frame, results_dir, figures_dir: "## Figures")
    out = tmp_path / "reproduce"
    assert cli.main(["reproduce", "--quick", "--out", str(out), "--workers", "1", "--no-progress"]) == 0
    check_quick_report(out, capsys.readouterr().out)
    assert set(pd.read_csv(out / "episodes.csv")["n_steps"]) == {SHORT_STEPS}


@pytest.mark.slow
def test_quick_reproduce_with_whole_episodes(tmp_path, capsys):
    out = tmp_path / "reproduce"
    assert cli.main(["reproduce", "--quick", "--out", str(out), "--workers", "2", "--no-progress"]) == 0
    check_quick_report(out, capsys.readouterr().out)
