"""The command line's handling of what a new user trips over: bad input is one line on stderr with exit
code 2, written before any work and leaving no file; Ctrl-C stops a run at once, with one line, no
worker left and nothing half-written, and a rerun resumes."""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from agents.config import AGENT_CONFIG_DIR
from benchmarks import cli, episodes, runner
from bilateral_env.config import UserError
from engine.atomic import check_output_dir, check_output_file

REPO = Path(__file__).resolve().parent.parent


def files_under(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*"))


def one_error_line(capsys, command: str) -> str:
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"bilateral-bench {command}: error: "), err
    return lines[0]


# ------------------------------------------------------------------------------------ output paths
CONFIG = str(AGENT_CONFIG_DIR / "ppo_active.yaml")
# (command, argv, the flag the message names); {under} is a path under a file, {tmp} the test's folder.
OUTPUT_CASES = [
    ("evaluate", ["--subjects", "S1", "--out", "{under}"], "--out"),
    ("report", ["--results", "{tmp}", "--out", "{under}"], "--out"),
    ("reproduce", ["--quick", "--out", "{under}"], "--out"),
    ("train", ["--config", CONFIG, "--out", "{under}"], "--out"),
    ("compare", ["--agents", "{tmp}/run", "--out", "{under}"], "--out"),
    ("benchmark", ["--quick", "--out", "{under}"], "--out"),
    ("record", ["--max-steps", "2", "--out", "{under}/ep.rrd"], "--out"),
    ("record", ["--max-steps", "2", "--video", "{under}/ep.mp4"], "--video"),
    ("perf", ["--envs", "BilateralActive-v0", "--json", "{under}/perf.json"], "--json"),
    ("search-references", ["--out", "{under}/references.yaml"], "--out"),
    ("ipam-report", ["--out", "{under}"], "--out"),
    ("records", ["--db", "{tmp}/r.db", "replay", "1", "--out", "{under}"], "--out"),
    ("records", ["--db", "{under}/r.db", "add-patient", "--name", "a", "--arm", "P50M"], "--db"),
]


@pytest.mark.parametrize(("command", "argv", "flag"), OUTPUT_CASES,
                         ids=[f"{c[0]}{c[2]}" for c in OUTPUT_CASES])
def test_an_output_under_a_file_is_one_line_before_any_work(command, argv, flag, tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("kept")
    argv = [a.format(under=blocker / "sub", tmp=tmp_path) for a in argv]
    before = files_under(tmp_path)
    start = time.perf_counter()
    assert cli.main([command, *argv]) == cli.EXIT_USER_ERROR
    assert time.perf_counter() - start < 15.0  # no episode, no benchmark, no training ran (those take minutes)
    line = one_error_line(capsys, command)
    assert f"{flag} " in line and f"{blocker} is a file, not a folder" in line
    assert files_under(tmp_path) == before and blocker.read_text() == "kept"


def test_a_video_where_no_file_can_be_made_is_refused_before_rendering(capsys):
    start = time.perf_counter()
    assert cli.main(["record", "--video", "/proc/ep.mp4"]) == cli.EXIT_USER_ERROR
    assert time.perf_counter() - start < 15.0
    assert "--video /proc/ep.mp4: cannot create a file in /proc" in one_error_line(capsys, "record")


def test_output_checks_create_nothing_and_name_the_blocking_file(tmp_path):
    blocker = tmp_path / "f"
    blocker.write_text("")
    assert check_output_dir(tmp_path / "new" / "deeper", "--out") == tmp_path / "new" / "deeper"
    assert check_output_file(tmp_path / "new" / "x.json", "--json") == tmp_path / "new" / "x.json"
    assert sorted(tmp_path.iterdir()) == [blocker]  # neither made a folder nor left its probe
    with pytest.raises(UserError, match=f"--out {blocker}: {blocker} is a file, not a folder"):
        check_output_dir(blocker, "--out")
    with pytest.raises(UserError, match=f"--json {tmp_path}: is a folder, not a file"):
        check_output_file(tmp_path, "--json")


def test_a_yaml_syntax_error_names_the_file_and_line(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("algorithm: ppo\nenv_ids: [BilateralActive-v0\nseed: 0\n")
    assert cli.main(["train", "--config", str(bad), "--out", str(tmp_path / "run")]) == cli.EXIT_USER_ERROR
    line = one_error_line(capsys, "train")
    assert f"{bad}: not valid YAML: " in line and "line 3, column 5" in line
    assert not (tmp_path / "run").exists()


# ------------------------------------------------------------------------------------ interrupt
INTERRUPT_DESIGN = runner.Design(subjects=("S1",), protocols=("passive",), seeds=(0, 1, 2, 3))  # 8 episodes
# 8, not 4: under a loaded machine's scheduling all 4 could end before the signal came (exit 0, seen twice
# on 18 December beside two other runs); after the first of 8 at least 3 more episode lengths remain.
INTERRUPT_ARGS = ["evaluate", "--policy", "fuzzy", "--subjects", "S1", "--protocols", "passive",
                  "--seeds", "0", "1", "2", "3", "--workers", "2", "--no-progress"]


def ours(stderr: str) -> list[str]:
    """stderr without gymnasium's warnings that the v0 ids are out of date (one per worker and id)."""
    lines = stderr.splitlines()
    return [line for i, line in enumerate(lines) if "DeprecationWarning: " not in line
            and not (line.strip() == "logger.deprecation(" and i and "DeprecationWarning: " in lines[i - 1])]


def default_sigint() -> None:
    """A terminal's foreground job has SIGINT at its default; a suite started in the background (``./test.sh
    &`` from a script: the shell ignores SIGINT there, and children inherit it) would hand the command an
    ignored one, and Python then installs no KeyboardInterrupt at all (the "no exit within 10 s" seen
    three times on 18 December, every time under ``&``)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def finished_episodes(out: Path) -> list[Path]:
    """The episodes' done-marks; not the hidden temporaries of their atomic writes (``.<stem>.<pid>.<random>
    .tmp.json``, engine/atomic.py), which pathlib's glob matches too: an interrupt sent on seeing one
    came before any episode was done ("0 of 8 kept", seen twice under load)."""
    return sorted(p for p in (out / "episodes").glob("*.json") if not p.name.startswith("."))


def wait_for_first_episode(process: subprocess.Popen, out: Path, timeout_s: float = 120.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not finished_episodes(out):
        assert process.poll() is None, "the evaluation ended before its first episode"
        assert time.monotonic() < deadline, "no episode within the time limit"
        time.sleep(0.05)


def test_ctrl_c_stops_at_once_with_one_line_no_worker_left_and_a_rerun_resumes(tmp_path, monkeypatch):
    psutil = pytest.importorskip("psutil")
    out, err_path = tmp_path / "out", tmp_path / "stderr.txt"
    env = {**os.environ, "PYTHONPATH": str(REPO), "PYTHONFAULTHANDLER": "1"}   # SIGABRT dumps its threads
    with err_path.open("w") as err:  # a file, not a pipe: the exit is timed, not the pipe's last holder
        process = subprocess.Popen([sys.executable, "-m", "benchmarks.cli", *INTERRUPT_ARGS, "--out", str(out)],
                                   cwd=tmp_path, env=env, stdout=subprocess.DEVNULL, stderr=err,  # a core file: there
                                   start_new_session=True,  # its own process group, as a terminal's job
                                   preexec_fn=default_sigint)
    try:
        wait_for_first_episode(process, out)
        workers = psutil.Process(process.pid).children(recursive=True)
        os.killpg(process.pid, signal.SIGINT)  # as Ctrl-C: to the whole group, workers included
        start = time.monotonic()
        try:
            code = process.wait(timeout=10)
        except subprocess.TimeoutExpired:   # say where it waits
            os.kill(process.pid, signal.SIGABRT)
            process.wait(timeout=10)
            with contextlib.suppress(ProcessLookupError):   # its workers, which the abort leaves behind
                os.killpg(process.pid, signal.SIGKILL)
            pytest.fail("no exit within 10 s of the interrupt; its threads:\n" + err_path.read_text()[-6000:])
        exit_s = time.monotonic() - start
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    _, alive = psutil.wait_procs(workers, timeout=3)
    assert len(workers) >= 2 and alive == []
    assert code == cli.EXIT_INTERRUPTED and exit_s < 5.0   # measured 0.1-0.2 s idle; room for a loaded CI
    stderr = err_path.read_text()
    assert "Traceback" not in stderr
    [line] = ours(stderr)
    told = re.fullmatch(rf"bilateral-bench evaluate: interrupted: (\d) of 8 episodes kept in {re.escape(str(out))}; "
                        "rerun the same command to resume", line)
    assert told, stderr
    kept = finished_episodes(out)
    assert 1 <= int(told.group(1)) <= len(kept) < 8
    assert list(out.rglob("*.tmp*")) == []
    # The rerun keeps every finished episode (its files are whole) and runs only the others (cut short).
    stamps = {p: p.stat().st_mtime_ns for p in kept}
    monkeypatch.setattr(episodes, "run_episode", short_episode)
    frame = runner.evaluate("fuzzy", INTERRUPT_DESIGN, out, workers=1, progress=False)
    assert (frame.attrs["episodes_reused"], frame.attrs["episodes_run"]) == (len(kept), 8 - len(kept))
    assert {p: p.stat().st_mtime_ns for p in kept} == stamps
    assert all(json.loads(p.read_text())["metrics"]["n_steps"] > 10 for p in kept)


def short_episode(env_id, policy, seed, _run=episodes.run_episode, **env_kwargs):
    return _run(env_id, policy, seed, max_episode_steps=10, **env_kwargs)
