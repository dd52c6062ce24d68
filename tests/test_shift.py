"""bilateral-bench shift (issue 21, item 7): each shift changes its one parameter of the env and nothing else,
the nominal shift is the benchmark's own episode, a shift's parameters key its episodes, the sensor offset is
exact, and the command's summary is the frame's numbers on the fixed scale."""

from __future__ import annotations

import dataclasses
import json

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest

import bilateral_env  # noqa: F401  (registers the ids)
from benchmarks import benchmark as bench
from benchmarks import cli, runner
from benchmarks import shift as sh
from benchmarks.normalisation import get_normalized_score
from bilateral_env.anthropometry import TABLE_V_LENGTHS
from bilateral_env.config import ConfigError
from bilateral_env.patient import ArmProfile
from bilateral_env.sensors import ForceSensors, SensorModel
from engine import keys
from engine.policies import load_policy
from engine.rollout import rollout_by_id

TINY = dataclasses.replace(bench.QUICK, stages=(5,), seeds=(0,), max_steps=4)
SHIFT = {s.name: s for s in sh.SHIFTS}


@pytest.fixture(scope="module", autouse=True)
def _frozen_digest(frozen_configs_digest):
    """Every test of the module under conftest's frozen configs digest."""


def first_episode(shift: str, patient: str = "v1", stage: int = 5) -> sh.ShiftedEpisode:
    quick = bench.DESIGNS[patient, True]
    design = dataclasses.replace(quick, stages=(stage,), seeds=quick.seeds[:1])
    return sh.shifted_episodes("fuzzy", "", "active", design, SHIFT[shift])[0]


def make(episode: sh.ShiftedEpisode):
    return gym.make(episode.env_id, **episode.env_kwargs()).unwrapped


def upper_bound(cls, name: str) -> float:
    return next(f for f in dataclasses.fields(cls) if f.name == name).metadata["hi"]


# ------------------------------------------------------------------------------- what each shift changes

def test_the_nominal_shift_is_the_benchmarks_episode_bit_for_bit():
    shifted = first_episode("nominal")
    plain = bench.family_episodes("fuzzy", "active", TINY)[0]
    assert shifted.env_kwargs() == plain.env_kwargs() == {"subject": "S8", "stage": 5}
    runs = [rollout_by_id(e.env_id, load_policy("fuzzy"), e.seed, max_steps=6, **e.env_kwargs())
            for e in (shifted, plain)]
    assert runs[0].score == runs[1].score and runs[0].steps == runs[1].steps == 6


@pytest.mark.parametrize("shift, length", [("arm_75cm", 0.75), ("arm_100cm", 1.00)])
def test_arm_shifts_scale_every_subjects_segments_to_the_arm_length(shift, length):
    env = make(first_episode(shift))
    assert {s.arm_length for s in env.configs.subjects.subjects.values()} == {length}
    arm = env.physics.arm
    # 004 Table V's proportions (anthropometry.py): the segments split the arm length.
    assert arm.upper.length == pytest.approx(length * TABLE_V_LENGTHS[0] / sum(TABLE_V_LENGTHS), rel=1e-12)
    assert arm.upper.length + arm.lower.length + arm.hand.length == pytest.approx(length, rel=1e-12)


def test_spasticity_max_is_the_config_bounds_at_stage_5_only():
    episode = first_episode("spasticity_max")
    env = make(episode)
    profile = env.patient_cfg.stage(5)
    assert profile.spasticity_gain == upper_bound(ArmProfile, "spasticity_gain") == 2.0
    assert profile.spasm_torque == upper_bound(ArmProfile, "spasm_torque") == 10.0
    nominal = make(first_episode("nominal")).patient_cfg
    assert env.patient_cfg.stage(6) == nominal.stage(6) and env.patient_cfg.stage(7) == nominal.stage(7)
    assert {e.stage for e in sh.shifted_episodes("fuzzy", "", "active", bench.QUICK, SHIFT["spasticity_max"])} == {5}


def test_spasticity_max_on_the_spastic_patient_raises_its_reflex_and_clonus_to_their_bounds():
    from bilateral_env.spasticity import SpasticStage

    env = make(first_episode("spasticity_max", "v2"))
    stage5, nominal = env.patient_cfg.spastic.stages["5"], make(first_episode("nominal", "v2")).patient_cfg.spastic
    bound = upper_bound(SpasticStage, "reflex_stiffness")
    assert stage5.reflex_stiffness == (bound, bound) and stage5.reflex_max_torque == (20.0, 20.0)
    assert stage5.clonus_torque == upper_bound(SpasticStage, "clonus_torque")
    # The partial override keeps what it does not name (config.replace_checked).
    assert stage5.catch_fraction == nominal.stages["5"].catch_fraction
    assert env.patient_cfg.spastic.stages["6"] == nominal.stages["6"]


def test_sensor_and_delay_shifts_set_their_one_value():
    bias, delay = make(first_episode("sensor_bias_5n")), make(first_episode("reaction_delay_300ms"))
    nominal = make(first_episode("nominal"))
    assert bias.physics.sensors.cfg.bias_offset == (0.0, 0.0, 5.0)
    assert dataclasses.replace(bias.patient_cfg, sensor=nominal.patient_cfg.sensor) == nominal.patient_cfg
    assert delay.patient_cfg.reaction_delay == 0.3
    undelayed = dataclasses.replace(delay.patient_cfg, reaction_delay=nominal.patient_cfg.reaction_delay)
    assert undelayed == nominal.patient_cfg


def test_the_bias_offset_adds_exactly_to_the_drawn_bias_of_both_sensors():
    base = SensorModel(noise_std=0.1, bias_std=0.3, filter_cutoff=8.0)
    offset = dataclasses.replace(base, bias_offset=(1.0, -2.0, 5.0))
    plain, shifted = ForceSensors(base, 0.002), ForceSensors(offset, 0.002)
    plain.draw_bias(np.random.default_rng(7))
    shifted.draw_bias(np.random.default_rng(7))
    np.testing.assert_allclose(shifted.bias - plain.bias, [[1.0, -2.0, 5.0]] * 2, rtol=0, atol=1e-15)


def test_an_out_of_range_bias_offset_names_the_key():
    with pytest.raises(ConfigError, match=r"patient.sensor.bias_offset\[2\]: 25.0 out of range"):
        gym.make("BilateralActive-v1", patient={"sensor": {"bias_offset": [0.0, 0.0, 25.0]}})


def test_a_shifts_parameters_are_part_of_its_episodes_key():
    one = first_episode("reaction_delay_300ms")
    digest = keys.files_digest(keys.episode_files(one.env_id, one.policy))
    other = dataclasses.replace(one, shift_spec=json.dumps({"patient": {"reaction_delay": 0.35}, "arm_length": None}))
    assert keys.episode_key(one, digest) != keys.episode_key(other, digest)
    assert keys.episode_key(one, digest) != keys.episode_key(first_episode("nominal"), digest)


# ------------------------------------------------------------------------------- the command

@pytest.fixture(scope="module")
def tiny_shift(tmp_path_factory):
    out = tmp_path_factory.mktemp("shift")
    shifts = [SHIFT[n] for n in ("nominal", "sensor_bias_5n", "spasticity_max")]
    summary = sh.run_shifts(("fuzzy", "limp"), "active", TINY, shifts, out, workers=1, progress=False)
    return out, summary, shifts


def test_the_summary_is_the_frames_means_on_the_fixed_scale(tiny_shift):
    out, summary, _ = tiny_shift
    frame = pd.read_csv(out / "episodes.csv")
    assert summary["score"] == "normalised"
    assert set(summary["shifts"]) == {"nominal", "sensor_bias_5n", "spasticity_max"}
    for (shift, policy), rows in frame.groupby(["shift", "policy"]):
        entry = summary["shifts"][shift][policy]
        assert entry["mean"] == pytest.approx(float(np.mean(get_normalized_score("active", rows["raw"]))), abs=1e-12)
        assert entry["episodes"] == len(rows) == 1 and entry["stops"] == int(rows["stopped"].sum())
    diff = summary["against_fuzzy"]["sensor_bias_5n"]["limp"]
    rows = frame[frame["shift"] == "sensor_bias_5n"].set_index("policy")["normalised"]
    assert diff["mean"] == pytest.approx(rows["limp"] - rows["fuzzy"], abs=1e-12) and diff["pairs"] == 1
    assert "fuzzy" not in summary["against_fuzzy"]["nominal"]


def test_the_shifted_episodes_differ_from_the_nominal_ones(tiny_shift):
    frame = pd.read_csv(tiny_shift[0] / "episodes.csv")
    limp = frame[frame["policy"] == "limp"].set_index("shift")["raw"]
    assert limp["sensor_bias_5n"] != limp["nominal"] and limp["spasticity_max"] != limp["nominal"]


def test_a_rerun_computes_nothing_and_the_report_lists_every_shift(tiny_shift, monkeypatch):
    out, summary, shifts = tiny_shift
    calls = []
    monkeypatch.setattr(sh, "SHIFTED", dataclasses.replace(sh.SHIFTED, job=lambda key, config: calls.append(key)))
    assert sh.run_shifts(("fuzzy", "limp"), "active", TINY, shifts, out, workers=1, progress=False) == summary
    assert calls == []
    report = (out / "report.md").read_text()
    assert "This run computed 0 episodes" in report
    for shift in shifts:
        assert f"| {shift.name} | {shift.what} |" in report and f"| {shift.name} | limp |" in report


def test_fuzzy_is_required_and_bad_seeds_are_refused(tmp_path, capsys):
    with pytest.raises(runner.BadInputError, match="must include 'fuzzy'"):
        sh.run_shifts(("limp",), "active", TINY, sh.SHIFTS[:1], tmp_path / "a", workers=1, progress=False)
    assert cli.main(["shift", "--seeds", "0", "--out", str(tmp_path / "b")]) == 2
    assert "--seeds must be 1..10" in capsys.readouterr().err
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_stop_reasons_group_by_the_watchdogs_quantity_with_the_largest_value():
    from bilateral_env.safety import describe_violation

    reasons = ["handle_speed (0.252) at substep 16", "handle_speed (0.264) at substep 1",
               "simulator_instability (MuJoCo warnings [3])", describe_violation(5, 5, 0.0)]
    grouped = sh.stop_reasons(reasons)
    assert grouped["handle_speed"] == {"episodes": 2, "largest": 0.264}
    assert grouped["simulator_instability"] == {"episodes": 1, "largest": None}
    assert sum(r["episodes"] for r in grouped.values()) == len(reasons) and len(grouped) == 3
