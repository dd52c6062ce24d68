"""The benchmark's facts have one home each (STYLE 18): families from the protocols, the subjects' split
and the Brunnstrom stages in configs/subjects.yaml; every command reads them from there."""

from __future__ import annotations

import inspect

import gymnasium as gym
import pytest

import bilateral_env
from agents import probe
from agents.config import AGENT_CONFIG_DIR, AgentConfig, DistillConfig
from benchmarks import benchmark, compare, runner, search_references
from bilateral_env.anthropometry import SubjectsConfig
from bilateral_env.config import CONFIG_DIR, ConfigError, load_yaml
from bilateral_env.patient import PatientConfig
from bilateral_env.protocols import PROTOCOLS


def test_families_derived_from_the_protocols_are_the_ones_written_out_before():
    assert bilateral_env.FAMILIES == {
        "passive": ("BilateralPassive-v1", "BilateralPassiveAbduction-v1"),
        "active": ("BilateralActive-v1", "BilateralActiveAbduction-v1"),
        "self": ("BilateralSelfMimic-v1", "BilateralSelfCooperative-v1"),
    }
    assert list(bilateral_env.FAMILIES) == ["passive", "active", "self"]   # the reports' order
    for patient, version in (("PAPER_FAMILIES", "v0"), ("SPASTIC_FAMILIES", "v2")):
        assert getattr(bilateral_env, patient) == {family: tuple(i.replace("-v1", f"-{version}") for i in ids)
                                                   for family, ids in bilateral_env.FAMILIES.items()}
    assert bilateral_env.FAMILY_OF_PROTOCOL == {"passive": "passive", "active": "active", "self_mimic": "self",
                                                "self_cooperative": "self"}


def test_a_family_has_stiffness_where_its_protocols_keep_a_spring():
    assert bilateral_env.FAMILY_HAS_STIFFNESS == {"passive": True, "active": True, "self": False}
    for name, protocol in PROTOCOLS.items():   # the protocol's own word: K acts only with a reference
        family = bilateral_env.FAMILY_OF_PROTOCOL[name]
        assert bool(protocol.effective_stiffness(2000.0)) == bilateral_env.FAMILY_HAS_STIFFNESS[family]


def test_the_split_and_the_stages_come_from_the_subjects_config():
    data = load_yaml(CONFIG_DIR / "subjects.yaml")
    assert bilateral_env.TRAINING_SUBJECTS == tuple(data["split"]["training"]) == tuple(f"S{i}" for i in range(1, 8))
    assert bilateral_env.HELD_OUT_SUBJECTS == tuple(data["split"]["held_out"]) == ("S8", "S9", "S10")
    assert bilateral_env.BRUNNSTROM_STAGES == tuple(data["stages"]) == (5, 6, 7)
    assert set(runner.ALL_SUBJECTS) == {*bilateral_env.TRAINING_SUBJECTS, *bilateral_env.HELD_OUT_SUBJECTS}


def test_the_patient_has_a_profile_for_every_stage_and_no_other():
    patient = PatientConfig.load()
    assert sorted(int(s) for s in patient.stages) == list(bilateral_env.BRUNNSTROM_STAGES)
    assert sorted(int(s) for s in patient.spastic.stages) == list(bilateral_env.BRUNNSTROM_STAGES)
    stage_ids = [i for i in bilateral_env.STAGE_VARIANT_IDS if i.startswith("BilateralActive-Stage")]
    assert sorted(stage_ids) == sorted(f"BilateralActive-Stage{s}-{v}" for s in (5, 6, 7) for v in ("v0", "v1", "v2"))


def test_the_env_refuses_a_stage_outside_the_config():
    with pytest.raises(ValueError, match=r"Brunnstrom stage \(5, 6, 7\).*got 4"):
        gym.make("BilateralActive-v1", stage=4)


def test_every_command_evaluates_on_the_held_out_subjects_and_trains_on_the_others():
    held_out, training = bilateral_env.HELD_OUT_SUBJECTS, set(bilateral_env.TRAINING_SUBJECTS)
    assert benchmark.FULL.subjects == held_out and benchmark.FULL.stages == bilateral_env.BRUNNSTROM_STAGES
    assert inspect.signature(compare.compare).parameters["subjects"].default == held_out
    assert bilateral_env.TRAINING_SUBJECTS == probe.TRAINING_SUBJECTS and held_out == probe.HELD_OUT_SUBJECTS
    assert {e.subject for f in bilateral_env.FAMILIES for e in search_references.training_episodes(f)} <= training
    for path in sorted(AGENT_CONFIG_DIR.glob("*.yaml")):
        config = (DistillConfig if path.name.startswith("distill") else AgentConfig).load(path)
        assert set(config.population.subjects) <= training, path.name
        if hasattr(config, "evaluation"):
            assert config.evaluation.subjects == held_out, path.name


def test_the_subjects_config_refuses_a_split_that_leaks(tmp_path):
    text = (CONFIG_DIR / "subjects.yaml").read_text()
    (tmp_path / "leak.yaml").write_text(text.replace("held_out: [S8, S9, S10]", "held_out: [S7, S8, S9, S10]"))
    with pytest.raises(ConfigError, match=r"\['S7'\] are both training and held out"):
        SubjectsConfig.load(tmp_path / "leak.yaml")
    (tmp_path / "unknown.yaml").write_text(text.replace("held_out: [S8, S9, S10]", "held_out: [S8, S11]"))
    with pytest.raises(ConfigError, match=r"split.held_out.*unknown: \['S11'\]"):
        SubjectsConfig.load(tmp_path / "unknown.yaml")
