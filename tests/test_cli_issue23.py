"""Issue 23's command-line items: what evaluate says and runs, help texts, search-references' default
output, an atomic .rrd, and Ctrl-C in train and search-references."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from benchmarks import cli
from bilateral_env.config import CONFIG_DIR

REPO = Path(__file__).resolve().parent.parent


def _help(*argv: str) -> str:
    out = subprocess.run([sys.executable, "-m", "benchmarks.cli", *argv, "--help"], cwd=REPO, capture_output=True,
                         text=True, check=True)
    return " ".join(out.stdout.split())


def test_evaluate_lists_every_policy_and_runs_the_oracle(tmp_path, capsys):
    text = _help("evaluate")
    assert all(name in text for name in ("limp", "nominal", "best_fixed", "oracle", "fuzzy", "stiff"))
    assert cli.main(["evaluate", "--policy", "oracle", "--subjects", "S1", "--protocols", "active", "--exercises",
                     "flexion", "--out", str(tmp_path / "ev"), "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "the paper's patient (the v0 ids: BilateralActive-v0)" in out
    assert "1 episodes (1 run, 0 reused)" in out and "mean raw score -" in out
    assert "active: no normalised score: the fixed scale is of ['BilateralActive-v1'" in out


@pytest.mark.parametrize("argv, phrase", [
    (("ipam-report",), "--env-id ENV_ID an iPAM env id"),
    (("search-references",), "--families"),
    (("search-references",), "worker processes scoring candidates"),
    (("records", "--db", "x", "add-patient"), "--notes NOTES free text about the patient"),
    (("train-sweep",), "(no ADDRESS, --cpus CPUs)"),
    (("train",), "agents/configs/ppo_active.yaml"),
])
def test_help_texts(argv, phrase):
    assert phrase in _help(*argv)


def test_search_references_does_not_write_the_packages_references_by_default():
    from benchmarks.search_references import output_path

    args = cli.build_parser().parse_args(["search-references"])
    assert output_path(args) == Path("results/references/references.yaml")
    assert output_path(args).resolve() != (CONFIG_DIR / "references.yaml").resolve()
    v2 = cli.build_parser().parse_args(["search-references", "--patient", "v2"])
    assert output_path(v2) == Path("results/references/references_v2.yaml")
    assert str(CONFIG_DIR / "references.yaml") in _help("search-references")


def test_record_writes_the_rrd_atomically(tmp_path, capsys):
    out = tmp_path / "ep.rrd"
    assert cli.main(["record", "--max-steps", "3", "--out", str(out)]) == 0
    assert out.stat().st_size > 1000 and out.read_bytes()[:4] == b"RRF2"   # rerun's file magic
    assert [p.name for p in tmp_path.iterdir()] == ["ep.rrd"]              # no temporary left beside it


def _interrupt(argv, wait_for: Path, timeout: float):
    """Run the command in its own process group, Ctrl-C the group (a terminal's) once ``wait_for``
    exists; returns (returncode, stderr, seconds from the signal to the exit)."""
    proc = subprocess.Popen([sys.executable, "-m", "benchmarks.cli", *argv], cwd=REPO, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + timeout
    while not wait_for.exists() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.2)
    time.sleep(2.0)   # into the work
    start = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    return proc.returncode, err, time.monotonic() - start


@pytest.mark.slow
def test_ctrl_c_in_train_is_one_line_and_no_worker_left(tmp_path):
    run = tmp_path / "run"
    rc, err, seconds = _interrupt(["train", "--config", "ppo_active.yaml", "--timesteps", "100000", "--out", str(run),
                                   "--no-progress"], run / "tb", 180)
    assert rc == cli.EXIT_INTERRUPTED and len(err.splitlines()) == 1, err
    assert err.startswith("bilateral-bench train: interrupted") and seconds < 30
    assert not (run / "model.zip").exists()


@pytest.mark.slow
def test_ctrl_c_in_search_references_writes_nothing(tmp_path):
    out = tmp_path / "refs" / "references.yaml"
    rc, err, seconds = _interrupt(["search-references", "--families", "self", "--workers", "1", "--out", str(out)],
                                  tmp_path / "never", 15)
    assert rc == cli.EXIT_INTERRUPTED and err == "bilateral-bench search-references: interrupted\n"
    assert seconds < 30 and not out.exists()
