"""check-best-fixed (benchmarks/best_fixed_check.py): its probes are one step along one component, and a
family's check gives each probe's paired normalised difference to best_fixed, resumed from its files."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import yaml

from benchmarks.best_fixed_check import check_family, probe_actions, probe_score
from bilateral_env.layout import gains_from_action
from engine.workers import Workers


@pytest.mark.parametrize(("base", "gains", "expected"), [(0.0, ("damping", "stiffness"), 24), (0.0, ("damping",), 12),
                                                         (1.0, ("damping", "stiffness"), 12)])
def test_each_probe_moves_one_arms_one_axis_one_gain_by_delta(base, gains, expected):
    action = np.full(12, base, np.float32)
    probes = probe_actions(action, gains, 0.25)
    assert len(probes) == expected   # at the bound +1 only the -delta step is a new action
    for name, probe in probes.items():
        changed = np.flatnonzero(probe != action)
        assert len(changed) == 1 and abs(probe[changed[0]] - action[changed[0]]) == pytest.approx(0.25)
        u_b, _ = gains_from_action(probe)
        assert ("U_B" in name) == (not np.array_equal(u_b, gains_from_action(action)[0]))


class NoPool:
    def map(self, *args, **kwargs):
        raise AssertionError("a resumed check must not run episodes again")


def test_a_check_gives_the_paired_normalised_difference_and_resumes_from_its_files(tmp_path):
    gains = {"horizontal": {"damping": 0.0, "stiffness": 0.0}, "vertical": {"damping": 0.0, "stiffness": 0.0}}
    schedule = {"phases": {"move": gains, "hold": gains}, "features": {}}
    references = tmp_path / "references_v2.yaml"
    references.write_text(yaml.safe_dump({"search": {}, "families": {"self": {
        "best_fixed": {"master": gains, "slave": gains}, "oracle": {"master": schedule, "slave": schedule}}}}))
    episodes = [("BilateralSelfMimic-v2", "S8", 5, 11), ("BilateralSelfCooperative-v2", "S9", 7, 12)]
    base = tuple(0.0 for _ in range(12))
    fixed_raw = [probe_score((base, *e, 15)) for e in episodes]
    rows = [{"family": "self", "policy": "best_fixed", "env_id": e[0], "subject": e[1], "stage": e[2], "seed": e[3],
             "raw": r} for e, r in zip(episodes, fixed_raw)]
    rows += [{"family": "self", "policy": p, "env_id": e[0], "subject": e[1], "stage": e[2], "seed": e[3], "raw": raw}
             for p, raw in (("limp", -2.0), ("stiff", -3.0), ("oracle", 0.0)) for e in episodes]
    frame = pd.DataFrame(rows)
    with Workers(2) as pool:
        check = check_family(pool, "self", "v2", frame, tmp_path / "out", 0.5, references, max_steps=15,
                             log=lambda s: None)
    assert len(check["probes"]) == 12
    name = "slave z U_B +0.5"
    probe = np.zeros(12)
    probe[np.flatnonzero(probe_actions(np.zeros(12, np.float32), ("damping",), 0.5)[name])] = 0.5
    raw = [probe_score((tuple(probe), *e, 15)) for e in episodes]
    difference = np.array(raw) - fixed_raw
    # D4RL's scale: the worse of limp and stiff (stiff, -3) -> 0, the oracle (0) -> 1; the headroom scale from limp
    assert check["probes"][name]["mean"] == pytest.approx(np.mean(difference / (0.0 - -3.0)), abs=1e-12)
    assert check["probes"][name]["headroom_mean"] == pytest.approx(np.mean(difference / (0.0 - -2.0)), abs=1e-12)
    largest_headroom = max(p["headroom_mean"] for p in check["probes"].values())
    assert check["passes"] == {"d4rl": check["largest"]["mean"] <= 0.02, "headroom": largest_headroom <= 0.02}
    assert check["largest"]["mean"] == max(p["mean"] for p in check["probes"].values())
    again = check_family(NoPool(), "self", "v2", frame, tmp_path / "out", 0.5, references, max_steps=15,
                         log=lambda s: None)
    assert again == check
    # The stored probes belong to their episodes: a design without the second one runs them again.
    fewer = frame[frame["seed"] == 11]
    with pytest.raises(AssertionError, match="must not run episodes again"):
        check_family(NoPool(), "self", "v2", fewer, tmp_path / "out", 0.5, references, max_steps=15,
                     log=lambda s: None)
