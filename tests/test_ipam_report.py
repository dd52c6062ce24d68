"""``bilateral-bench ipam-report`` on a one-second movement: the files it writes, what they say, and that an
error while writing leaves the previous report as it was."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from benchmarks import cli
from benchmarks.reports import ipam_report
from bilateral_env.ipam.arm_model import SHOULDER_FLEXION
from bilateral_env.ipam.movement import Movement


def test_ipam_report_writes_its_files_on_a_short_movement(tmp_path, monkeypatch, capsys):
    rec = Movement.load()
    movement_file, out = tmp_path / "short.yaml", tmp_path / "report"
    movement_file.write_text(Movement("first_1s", rec.rate, rec.q[:51], rec.source).to_yaml())
    out.mkdir()
    (out / "stale.txt").write_text("from an earlier run")
    assert cli.main(["ipam-report", "--out", str(out), "--movement-file", str(movement_file)]) == 0
    # its files beside what the folder already held: another command's results are never removed
    assert sorted(p.name for p in out.iterdir()) == ["cyclograms.png", "report.md", "results.json", "stale.txt"]

    results = json.loads((out / "results.json").read_text())
    assert results["movement"] == "first_1s" and [c["case"] for c in results["cases"]] == [1, 2, 3, "fuzzy"]
    assert all(c["steps"] == 10 and c["stop"] is None for c in results["cases"])
    rms = np.array([c["rms"] for c in results["cases"]])
    # Table IV case 2 lowers the shoulder-flexion assistance: theta4 lags the recording most there
    assert rms[1, SHOULDER_FLEXION] > 1.5 * rms[0, SHOULDER_FLEXION]
    report = (out / "report.md").read_text()
    assert "over the 1 s movement (first_1s" in report
    for case in results["cases"]:   # the Markdown table holds the JSON's numbers
        row = next(line for line in report.splitlines() if line.startswith(f"| {case['case']} | ") and "(" in line)
        cells = re.findall(r"([\d.]+) \(([\d.]+)\)", row)
        assert [float(a) for a, _ in cells] == [round(v, 2) for v in case["rms"]]
    assert (out / "cyclograms.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    capsys.readouterr()

    # An error while writing (after the episodes) leaves the report there as it was, and no temporary folder.
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    cached = {case["case"]: case for case in results["cases"]}
    monkeypatch.setattr(ipam_report, "run_case", lambda env_id, case, movement: {
        **cached[case], "q_true": np.zeros((3, 6)), "q_prescribed": np.zeros((3, 6))})
    monkeypatch.setattr(ipam_report, "cyclogram_png", lambda results: 1 / 0)
    with pytest.raises(ZeroDivisionError):
        cli.main(["ipam-report", "--out", str(out), "--movement-file", str(movement_file)])
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report", "short.yaml"]
