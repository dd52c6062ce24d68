"""One table of policy names (controllers.registry) resolves every spec as the four tables it replaced did.

Before the registry, a name went to controllers.baselines.POLICIES, controllers.references' CONSTANTS and
make_reference / make_spastic_reference, or benchmarks.rollout's CONSTANT_REFERENCES and REFERENCE_NAMES,
depending on the name and on whether a family was given. :func:`old_policy` writes that rule down; every
name, family and patient must give the same class and the same actions (or the same searched table).
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from bilateral_env import FAMILIES, layout
from bilateral_env.config import CONFIG_DIR, ConfigError
from controllers import baselines, references, registry
from engine import agent_file
from engine.policies import BASELINE_NAMES, BENCHMARK_POLICIES, FAMILY_REFERENCES, REFERENCE_NAMES, load_policy

NAMES = ("fuzzy", "fixed", "stiff", "limp", "nominal", "best_fixed", "oracle")
OLD_BASELINES = {"fuzzy": baselines.FuzzyGainScheduler, "fixed": baselines.FixedGainAdmittance,
                 "stiff": baselines.StiffPositionControl, "limp": baselines.LimpAdmittance,
                 "nominal": baselines.NominalAction}
OLD_REFERENCES = ("limp", "nominal", "stiff", "best_fixed", "oracle")


def old_policy(name: str, family: str | None, patient: str):
    """benchmarks.rollout.load_policy's rule for names, as of f07c51c."""
    if name in OLD_REFERENCES and (name not in OLD_BASELINES or family is not None):
        make = references.make_spastic_reference if patient == "v2" else references.make_reference
        return make(name, family)
    return OLD_BASELINES[name]()


def _observation(seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.normal(0.0, 20.0, layout.OBS_SIZE)


@pytest.mark.parametrize("patient", ["v1", "v2"])
@pytest.mark.parametrize("family", [None, *FAMILIES])
@pytest.mark.parametrize("name", NAMES)
def test_a_name_gives_the_policy_the_old_tables_gave(name, family, patient):
    if name in FAMILY_REFERENCES and family is None:
        pytest.skip("per-family: refused without a family (test below)")
    try:
        old = old_policy(name, family, patient)
    except (FileNotFoundError, ConfigError) as exc:   # the spastic patient's searched references are not in
        with pytest.raises(type(exc), match=re.escape(str(exc))):   # this checkout, or not for this family yet
            load_policy(name, family, patient)
        return
    new = load_policy(name, family, patient)
    assert type(new) is type(old)
    if getattr(old, "privileged", False):   # the oracle: the same searched table, the same action on a state
        assert vars(new).keys() == vars(old).keys()
        assert getattr(new, "table", None) == getattr(old, "table", None)
        assert getattr(new, "schedule", None) == getattr(old, "schedule", None)
        return
    obs = np.stack([_observation(0), _observation(1)])
    np.testing.assert_array_equal(new.predict(obs)[0], old.predict(obs)[0])


def test_the_oracle_acts_on_the_patient_state_as_before():
    info = {"phase": np.array([1, 2]), "spasm": np.array([0.0, 0.5]), "reflex": np.array([1.0, 0.0]),
            "end_range": np.array([0.0, 2.0]), "drive": np.array([1.0, 0.6])}
    for patient in ("v1", "v2"):
        if patient == "v2" and not (CONFIG_DIR / "references_v2.yaml").is_file():
            continue
        new, old = load_policy("oracle", "active", patient), old_policy("oracle", "active", patient)
        new.observe(info)
        old.observe(info)
        np.testing.assert_array_equal(new.predict(_observation())[0], old.predict(_observation())[0])


def test_the_name_lists_derive_from_the_registry_in_their_commands_order():
    assert registry.names() == NAMES
    assert BASELINE_NAMES == ("fuzzy", "fixed", "stiff", "limp", "nominal")       # compare's rows, fuzzy first
    assert set(REFERENCE_NAMES) == set(OLD_REFERENCES)
    assert FAMILY_REFERENCES == ("best_fixed", "oracle")
    assert BENCHMARK_POLICIES == ("limp", "nominal", "stiff", "best_fixed", "fuzzy", "oracle")


def test_a_per_family_name_needs_a_family_and_the_patient_is_checked():
    with pytest.raises(ValueError, match="'oracle' is per episode family"):
        load_policy("oracle")
    with pytest.raises(ValueError, match="patient must be 'v1'.*got 'v3'"):
        load_policy("fuzzy", patient="v3")
    with pytest.raises(ValueError, match=r"unknown policy 'rigid'.*\['best_fixed',.*'stiff'\].*\.zip"):
        load_policy("rigid")


def test_the_agent_loader_reads_the_zip_paths(tmp_path):
    assert registry.is_file_spec("runs/x/model.zip") and not registry.is_file_spec("fuzzy")
    with pytest.raises(FileNotFoundError, match="nope.zip"):
        load_policy(tmp_path / "nope.zip")
    (tmp_path / "bad.zip").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a Stable-Baselines3 model"):   # engine.agent_file's check
        load_policy(tmp_path / "bad.zip")
    with pytest.raises(ValueError, match="already has the loader"):
        registry.register_loader(".zip", lambda path: None)
    registry.register_loader(".zip", agent_file.load_agent)   # the same loader again: harmless


def test_a_name_is_registered_once():
    with pytest.raises(ValueError, match="'fuzzy' is already registered"):
        registry.register("fuzzy", "controllers.baselines:LimpAdmittance")
    with pytest.raises(ValueError, match="ends in a registered file suffix"):
        registry.register("mine.zip", "controllers.baselines:LimpAdmittance")
    assert registry.names() == NAMES   # the refused registrations left the table as it was
