"""The references' search (benchmarks/search_references.py) and the shipped references it wrote."""

import pytest

from benchmarks import benchmark as bench
from benchmarks import search_references as search
from bilateral_env import FAMILIES
from controllers.references import ORACLE_STATES, Gains, PhaseOracle, ReferencesConfig, make_reference


def test_training_patients_are_apart_from_the_benchmarks():
    for family in FAMILIES:
        episodes = search.training_episodes(family)
        assert {e.subject for e in episodes}.isdisjoint(bench.HELD_OUT_SUBJECTS)
        assert {e.seed for e in episodes}.isdisjoint(bench.FULL.seeds)
        assert {e.env_id for e in episodes} == set(FAMILIES[family])
        assert {e.stage for e in episodes} == {5, 6, 7}


def test_the_grid_holds_stiffness_where_it_has_no_effect():
    assert len(search.grid_gains("active")) == 25 and len(search.grid_gains("passive")) == 25
    assert {g.stiffness for g in search.grid_gains("self")} == {0.0} and len(search.grid_gains("self")) == 5


def test_best_of_takes_the_highest_score_and_the_first_of_equals():
    candidates = [Gains(-1.0, 0.0), Gains(0.0, 0.0), Gains(1.0, 0.0)]
    scores = {-1.0: -3.0, 0.0: -1.0, 1.0: -2.0}
    assert search.best_of(candidates, lambda g: scores[g.damping]) == (Gains(0.0, 0.0), -1.0)


def test_the_shipped_references_cover_every_family_and_its_states():
    config = ReferencesConfig.load()
    for family in FAMILIES:
        refs = config.family(family)
        assert set(refs.oracle) == set(search.FAMILY_STATES[family]) <= set(ORACLE_STATES)
        assert isinstance(make_reference("oracle", family), PhaseOracle)
        fixed = make_reference("best_fixed", family)
        assert (fixed.u_damping, fixed.u_stiffness) == (refs.best_fixed.damping, refs.best_fixed.stiffness)


def test_the_oracle_sets_each_arm_from_its_state_and_needs_to_observe():
    oracle = PhaseOracle({"rest": Gains(1.0, 1.0), "move": Gains(-1.0, -0.5), "hold": Gains(0.0, 0.0),
                          "spasm": Gains(0.5, 0.5)})
    with pytest.raises(RuntimeError, match="privileged"):
        oracle.predict([0.0] * 45)
    oracle.observe({"phase": [1, 0], "spasm": [0.0, 0.9]})   # master moving, slave in a spasm
    action, _ = oracle.predict([0.0] * 45)
    per_role = action.reshape(2, 2, 3)   # (role, gain, axis)
    assert list(per_role[0, :, 0]) == [-1.0, -0.5] and list(per_role[1, :, 0]) == [0.5, 0.5]
