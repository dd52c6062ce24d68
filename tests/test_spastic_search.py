"""The v2 references (controllers/references.py, benchmarks/spastic_search.py) and the v2 benchmark's seeds."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from benchmarks import spastic_search as ss
from benchmarks.benchmark import FULL_V2, QUICK_V2, benchmark_seeds, family_episodes
from bilateral_env.config import ConfigError, from_mapping
from bilateral_env.layout import gains_from_action
from controllers.references import (
    FEATURE_TORQUE_NM,
    FEATURES,
    ArmGroupConstant,
    ArmSchedule,
    GroupGains,
    PhaseStateOracle,
    SpasticReferencesConfig,
    make_spastic_reference,
    state_features,
)


def info(phase=(0, 1), spasm=(0.0, 0.0), reflex=(0.0, 0.0), end_range=(0.0, 0.0), drive=(1.0, 1.0), stage=5):
    return {"phase": np.array(phase), "spasm": np.array(spasm), "reflex": np.array(reflex),
            "end_range": np.array(end_range), "drive": np.array(drive), "stage": stage}


@pytest.mark.parametrize("family", ["passive", "active", "self"])
def test_the_oracle_started_from_best_fixed_acts_as_best_fixed_in_every_state(family):
    rng = np.random.default_rng(0)
    x = rng.uniform(-1, 1, ss.dimension(family, "best_fixed"))
    fixed = ss.policy_of(family, "best_fixed", x)
    oracle = ss.policy_of(family, "oracle", ss.oracle_start(family, x))
    obs = np.zeros(45, np.float32)
    phases = [p for p in ({"passive": (0,), "active": (0, 1, 2), "self": (1, 2)}[family])]
    for phase in phases:
        oracle.observe(info(phase=(phase, phase), spasm=(0.0, 0.9), reflex=(0.0, 3.0), drive=(1.0, 0.4)))
        np.testing.assert_array_equal(oracle.predict(obs)[0], fixed.predict(obs)[0])


def test_best_fixed_has_its_own_gains_per_arm_and_axis_group():
    x = np.arange(12) / 10 - 0.55   # master x(B, K), y(B, K), z(B, K), then the slave's: the 12-value action
    u_b, u_k = gains_from_action(ss.policy_of("active", "best_fixed", x).predict(np.zeros(45))[0])
    np.testing.assert_allclose(u_b, [[-0.55, -0.35, -0.15], [0.05, 0.25, 0.45]], atol=1e-6)
    np.testing.assert_allclose(u_k, [[-0.45, -0.25, -0.05], [0.15, 0.35, 0.55]], atol=1e-6)
    # A references file of the first, plane-grouped searches still loads: x and y share the horizontal gains.
    plane = {"horizontal": {"damping": -0.35, "stiffness": -0.25}, "vertical": {"damping": -0.15, "stiffness": 0.1}}
    u_b, u_k = gains_from_action(ArmGroupConstant({r: from_mapping(GroupGains, plane) for r in ("master", "slave")})
                                 .predict(np.zeros(45))[0])
    np.testing.assert_allclose(u_b, [[-0.35, -0.35, -0.15]] * 2, atol=1e-6)
    np.testing.assert_allclose(u_k, [[-0.25, -0.25, 0.1]] * 2, atol=1e-6)
    # self: U_B alone is searched, U_K held at 0 (K has no effect there), each axis apart
    x = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]   # master x, y, z, slave x, y, z
    u_b, u_k = gains_from_action(ss.policy_of("self", "best_fixed", x).predict(np.zeros(45))[0])
    np.testing.assert_allclose(u_b, [[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]], atol=1e-6)
    assert np.all(u_k == 0.0)
    assert ss.decode_best_fixed("self", x)["slave"] == {
        axis: {"damping": b, "stiffness": 0.0} for axis, b in zip("xyz", x[3:])}


def test_a_feature_slope_moves_the_slave_gains_by_slope_times_feature_clipped():
    family = "passive"
    x = ss.oracle_start(family, np.zeros(ss.dimension(family, "best_fixed")))
    x[-6:] = [0.0, 0.0, 0.0, 0.0, -1.5, -2.0]   # end_range: U_B -1.5, U_K -2.0 per unit
    oracle = ss.policy_of(family, "oracle", x)
    half = 0.5 * FEATURE_TORQUE_NM
    oracle.observe(info(phase=(0, 0), end_range=(0.0, half)))
    u_b, u_k = gains_from_action(oracle.predict(np.zeros(45))[0])
    np.testing.assert_allclose(u_b[1], -0.75, atol=1e-6)
    np.testing.assert_allclose(u_k[1], -1.0, atol=1e-6)
    assert np.all(u_b[0] == 0.0) and oracle.state == ["rest", "end_range"]
    oracle.observe(info(phase=(0, 0), end_range=(0.0, 10 * FEATURE_TORQUE_NM)))
    assert np.all(gains_from_action(oracle.predict(np.zeros(45))[0])[1][1] == -1.0)   # clipped
    features = state_features(info(spasm=(0.0, 0.3), reflex=(0.0, 10.0), drive=(1.0, 0.25)))
    np.testing.assert_allclose(features[1], [0.3, 1.0, 0.0, 0.75])
    assert len(FEATURES) == features.shape[1]


def test_the_self_oracle_moves_the_slave_by_its_stage_offset_per_axis():
    family = "self"   # U_B alone: vector = master (move x, y, z, hold x, y, z), slave (same), 4 slopes, 3 x 3 offsets
    x = ss.oracle_start(family, np.full(ss.dimension(family, "best_fixed"), 0.25))
    assert ss.dimension(family, "oracle") == 12 + 4 + 9 and np.all(x[-13:] == 0.0)
    x[-9:] = [0.5, -0.5, 0.1, 0.0, 0.0, 0.0, -2.0, 1.0, 0.3]   # stage 5 (x, y, z), 6 (x, y, z), 7 (x, y, z)
    lo, hi = ss.bounds_of(family, "oracle")
    assert np.all(lo[-13:] == -ss.SLOPE_BOUND) and np.all(hi[:-13] == 1.0)
    oracle = ss.policy_of(family, "oracle", x)
    for stage, slave in ((5, [0.75, -0.25, 0.35]), (6, [0.25] * 3), (7, [-1.0, 1.0, 0.55])):   # clipped to [-1, 1]
        oracle.observe(info(phase=(1, 1), stage=stage))
        u_b, _ = gains_from_action(oracle.predict(np.zeros(45))[0])
        np.testing.assert_allclose(u_b[1], slave, atol=1e-6)
        np.testing.assert_allclose(u_b[0], 0.25, atol=1e-6)   # the master has no stage offset
    oracle.observe({k: v for k, v in info(phase=(1, 1)).items() if k != "stage"})
    with pytest.raises(KeyError, match="stage"):
        oracle.predict(np.zeros(45))
    with pytest.raises(ValueError, match="25 entries, got 24"):
        ss.policy_of(family, "oracle", x[:-1])
    decoded = ss.decode_oracle(family, x)["slave"]
    del decoded["stages"]["6"]
    with pytest.raises(ConfigError, match="an offset for every stage"):
        from_mapping(ArmSchedule, decoded, "oracle")


def test_a_plane_grouped_oracle_moves_x_and_y_together_by_its_slopes_and_stage_offsets():
    """The first searches' references (horizontal = x and y, vertical = z) keep acting as they did."""
    def g(b, k):
        return {"damping": b, "stiffness": k}

    zero = {"horizontal": g(0.0, 0.0), "vertical": g(0.0, 0.0)}
    master = {"phases": {"move": {"horizontal": g(0.1, 0.2), "vertical": g(0.3, 0.4)}}}
    slave = {"phases": {"move": {"horizontal": g(-0.2, 0.0), "vertical": g(0.5, -0.5)}},
             "features": {"spasm": g(0.5, -1.0)},
             "stages": {"5": {"horizontal": g(0.1, 0.0), "vertical": g(-0.1, 0.0)}, "6": zero, "7": zero}}
    oracle = PhaseStateOracle({"master": from_mapping(ArmSchedule, master), "slave": from_mapping(ArmSchedule, slave)})
    oracle.observe(info(phase=(1, 1), spasm=(0.0, 0.4), stage=5))
    u_b, u_k = gains_from_action(oracle.predict(np.zeros(45))[0])
    # slave: phase + 0.4 x slope + stage 5's offset; the master has neither
    np.testing.assert_allclose(u_b, [[0.1, 0.1, 0.3], [0.1, 0.1, 0.6]], atol=1e-6)
    np.testing.assert_allclose(u_k, [[0.2, 0.2, 0.4], [-0.4, -0.4, -0.9]], atol=1e-6)


@pytest.mark.parametrize("family", ["passive", "active", "self"])
@pytest.mark.parametrize("kind", ["best_fixed", "oracle"])
def test_a_plane_search_vector_widened_per_axis_acts_as_it_did(family, kind):
    """--warm-start plane: the per-axis search starts where the plane one stood, action for action."""
    rng = np.random.default_rng(3)
    x = rng.uniform(-1, 1, ss.dimension(family, kind, "plane"))
    wide = ss.widen(family, kind, x, "plane")
    assert wide.shape == (ss.dimension(family, kind),) and set(np.round(wide, 12)) == set(np.round(x, 12))
    plane, axis = ss.policy_of(family, kind, x, "plane"), ss.policy_of(family, kind, wide)
    phases = {"passive": [0], "active": [0, 1, 2], "self": [1, 2]}[family]
    for _ in range(20):
        state = info(phase=tuple(rng.choice(phases, 2)), spasm=tuple(rng.uniform(0, 1, 2)),
                     reflex=tuple(rng.uniform(0, 6, 2)), end_range=tuple(rng.uniform(0, 6, 2)),
                     drive=tuple(rng.uniform(0.3, 1, 2)), stage=int(rng.integers(5, 8)))
        for policy in (plane, axis):
            if kind == "oracle":
                policy.observe(state)
        np.testing.assert_array_equal(plane.predict(np.zeros(45))[0], axis.predict(np.zeros(45))[0])
    # best_fixed by hand: master horizontal (B, K), vertical (B, K), then the slave's -> x and y copy horizontal
    if kind == "best_fixed" and family != "self":
        np.testing.assert_array_equal(wide, x[[0, 1, 0, 1, 2, 3, 4, 5, 4, 5, 6, 7]])


def test_a_warm_search_starts_from_the_plane_search_and_is_scored_there_first(tmp_path):
    import pickle

    import cma

    from engine.rollout import rollout_by_id
    from engine.workers import Workers

    episodes = [ss.TrainingEpisode("BilateralSelfMimic-v2", "S1", 7, 1000)]
    budgets = {k: ss.Budget(2, 1) for k in ss.KINDS}
    with Workers(1) as pool:
        with pytest.raises(FileNotFoundError, match="no plane-grouped self best_fixed search at .*_plane"):
            ss.search_family(pool, "self", budgets, tmp_path, lambda _: None, episodes, warm="plane")
        with pytest.raises(ValueError, match="the oracle starts from the best fixed gains"):
            ss.search_family(pool, "self", budgets, tmp_path, lambda _: None, episodes, kinds=("oracle",))
        # a plane search's checkpoint: master horizontal, vertical; slave horizontal, vertical (U_B)
        x_plane = np.array([-1.0, 0.2, -0.3, 0.1])
        plane = {"best_x": x_plane, "es": cma.CMAEvolutionStrategy(x_plane, 0.17, {"verbose": -9})}
        ss.checkpoint_path(tmp_path, "self", "best_fixed", "_plane").write_bytes(pickle.dumps(plane))
        found = ss.search_family(pool, "self", budgets, tmp_path, lambda _: None, episodes, kinds=("best_fixed",),
                                 warm="plane")["best_fixed"]
    state = pickle.loads(ss.checkpoint_path(tmp_path, "self", "best_fixed").read_bytes())
    assert state["started"]["x0"] == [-1.0, -1.0, 0.2, -0.3, -0.3, 0.1]
    # the master's horizontal U_B, widened to x and y, is at its floor: those two entries start small
    assert state["started"]["stds"] == [1 / 6] * 2 + [1.0] * 4 and found["entries_at_a_bound"] == [0, 1]
    assert {k: v for k, v in ss._start_record(found).items() if "bound" in k} == {
        "entries_at_a_bound": [0, 1], "bound_initial_step": round(1 / 6, 6)}
    assert state["started"]["sigma0"] == found["sigma0"] == 0.3   # the budget's, above the plane search's 0.17
    # the start is scored first, and scores as the plane policy does (the same actions)
    ep = episodes[0]
    direct = rollout_by_id(ep.env_id, ss.policy_of("self", "best_fixed", x_plane, "plane"), ep.seed,
                           subject=ep.subject, stage=ep.stage).score
    assert found["start_score"] == pytest.approx(direct, abs=1e-12)
    assert found["evaluations"] == 1 + 2   # the start, then one generation of two
    # Resumed warm, the start record is rebuilt from the plane checkpoint and accepted; one kind alone writes
    # no references file (the run naming both does, once both have ended).
    out = tmp_path / "references_v2.yaml"
    assert ss.search(["self"], out, tmp_path, budgets, workers=1, log=lambda _: None, episodes={"self": episodes},
                     kinds=("best_fixed",), warm="plane") is None
    assert not out.exists()
    with pytest.raises(ValueError, match="entries, got 5"):
        ss.widen("self", "best_fixed", np.zeros(5), "plane")
    # A plane search whose step size is above the budget's keeps its own (self's plane oracle: 0.309 > 0.3).
    x_oracle = np.zeros(ss.dimension("self", "oracle", "plane"))
    plane = {"best_x": x_oracle, "es": cma.CMAEvolutionStrategy(x_oracle, 0.4, {"verbose": -9})}
    ss.checkpoint_path(tmp_path, "self", "oracle", "_plane").write_bytes(pickle.dumps(plane))
    with Workers(1) as pool:
        oracle = ss.search_family(pool, "self", {k: ss.Budget(2, 0) for k in ss.KINDS}, tmp_path, lambda _: None,
                                  episodes, kinds=("oracle",), warm="plane")["oracle"]
    assert oracle["sigma0"] == 0.4 and oracle["evaluations"] == 1   # the start, scored; no generation


def test_axis_groups_of_two_groupings_are_refused_naming_the_groupings():
    gains = {"damping": 0.0, "stiffness": 0.0}
    with pytest.raises(ConfigError, match=r"GroupGains gives the axis groups \['horizontal', 'z'\]; one grouping's, "
                                          r"all of it: \[\['horizontal', 'vertical'\], \['x', 'y', 'z'\]\]"):
        from_mapping(GroupGains, {"horizontal": gains, "z": gains})
    plane, axis = {"horizontal": gains, "vertical": gains}, {"x": gains, "y": gains, "z": gains}
    offsets = {stage: axis for stage in ("5", "6", "7")}
    with pytest.raises(ConfigError, match=r"phases and stage offsets mix the axis groupings \['axis', 'plane'\]"):
        from_mapping(ArmSchedule, {"phases": {"move": plane}, "stages": offsets})
    assert from_mapping(ArmSchedule, {"phases": {"move": axis}, "stages": offsets}).phases["move"].grouping == "axis"


def test_the_v2_envs_tell_the_oracle_the_affected_arms_stage():
    import gymnasium as gym

    env = gym.make("BilateralSelfMimic-v2", stage=6)
    _, first = env.reset(seed=0)
    assert first["stage"] == 6 and env.step(env.action_space.sample())[4]["stage"] == 6


def test_a_search_runs_resumes_from_its_checkpoint_and_writes_loadable_references(tmp_path):
    episodes = {"self": [ss.TrainingEpisode("BilateralSelfMimic-v2", "S1", 7, 1000)]}
    out = tmp_path / "references_v2.yaml"
    one = {"best_fixed": ss.Budget(popsize=3, generations=2), "oracle": ss.Budget(popsize=3, generations=1)}
    ss.search(["self"], out, tmp_path / "ck", one, workers=2, log=lambda _: None, episodes=episodes)
    two = {k: ss.Budget(popsize=3, generations=2) for k in ss.KINDS}
    document = ss.search(["self"], out, tmp_path / "ck", two, workers=2, log=lambda _: None, episodes=episodes)
    record = document["search"]["families"]["self"]
    for kind in ss.KINDS:
        history = record[kind]["convergence"]
        assert [h["generation"] for h in history] == [1, 2]   # resumed: nothing was rerun
        best = [h["best_so_far"] for h in history]
        assert best == sorted(best)
    assert "entries_at_a_bound" not in record["oracle"] and "entries_at_a_bound" not in record["best_fixed"]
    # The oracle starts from best_fixed (its first evaluation), so it scores at least as well on training.
    assert record["oracle"]["training_score"] >= record["best_fixed"]["training_score"]
    assert record["oracle"]["evaluations"] == 1 + 2 * 3
    config = SpasticReferencesConfig.load(out)
    policy = make_spastic_reference("oracle", "self", config)
    policy.observe(info(phase=(1, 2)))
    assert policy.predict(np.zeros(45))[0].shape == (12,)


def test_entries_the_start_holds_at_a_bound_take_smaller_first_steps():
    """BOUND_STEP x sigma0 on the entries within BOUND_MARGIN of either bound (the slopes' bounds are +-2),
    the others at sigma0; a start with none at a bound leaves CMA_stds unset."""
    x = np.zeros(ss.dimension("passive", "best_fixed"))
    assert ss.initial_steps("passive", "best_fixed", x) is None
    x[[0, 3, 5]] = -1.0, 0.985, 0.97   # the floor, 0.015 from the ceiling (in), 0.03 from it (out)
    stds = ss.initial_steps("passive", "best_fixed", x)
    assert np.flatnonzero(stds < 1).tolist() == [0, 3] and stds[0] == stds[3] == ss.BOUND_STEP == 1 / 6
    assert np.count_nonzero(stds == 1.0) == x.size - 2
    oracle = np.zeros(ss.dimension("self", "oracle"))
    oracle[-1] = 1.0   # a slope: well inside its bound of 2
    assert ss.initial_steps("self", "oracle", oracle) is None
    oracle[-1] = -1.99
    assert np.flatnonzero(ss.initial_steps("self", "oracle", oracle) < 1).tolist() == [oracle.size - 1]


def test_the_committed_per_axis_checkpoints_resume_under_the_bound_rule():
    """The rule replaced one that named self's master (MASTER_STEP): for self's warm starts it gives the same
    first steps, the master's entries, so docs/results/search_v2/self_*.pkl still resume; passive's began
    under it. (A physiology revision that restarts a family's searches replaces its row here.)"""
    import pickle

    folder = Path(__file__).parents[1] / "docs/results/search_v2"
    at_bound = {("self", "best_fixed"): [0, 1, 2], ("self", "oracle"): [0, 1, 2, 3, 4, 5],
                ("passive", "best_fixed"): [4, 7, 9], ("passive", "oracle"): [7, 9]}
    for (family, kind), entries in at_bound.items():
        x0, _ = ss.warm_start(folder, family, kind, "plane")
        stds = ss.initial_steps(family, kind, x0)
        assert np.flatnonzero(stds < 1).tolist() == entries
        started = pickle.loads(ss.checkpoint_path(folder, family, kind).read_bytes())["started"]
        assert started["stds"] == stds.tolist() and started["x0"] == x0.tolist()


def test_the_v2_benchmark_seeds_come_from_a_stream_no_training_default_reaches():
    from agents.config import AgentConfig, DistillConfig
    from bilateral_env.config import CONFIG_DIR

    seeds = set(FULL_V2.seeds)
    assert len(seeds) == 10 and QUICK_V2.seeds == FULL_V2.seeds[:2] == benchmark_seeds(2)
    training = set(ss.TRAINING_SEEDS) | set(range(2**16))   # configs' seeds plus env indices, small integers
    for path in sorted((CONFIG_DIR / "agents").glob("*.yaml")):
        cfg = (DistillConfig if path.name.startswith("distill") else AgentConfig).load(path.name)
        training |= {cfg.seed + i for i in range(64)}
    assert not seeds & training
    episodes = family_episodes("best_fixed", "active", FULL_V2)
    assert {e.env_id for e in episodes} == {"BilateralActive-v2", "BilateralActiveAbduction-v2"}
    assert {e.seed for e in episodes} == seeds


def test_the_v2_benchmark_runs_the_spastic_ids_and_shows_an_example_episode_per_family(tmp_path):
    import dataclasses
    import json

    from benchmarks.benchmark import benchmark

    design = dataclasses.replace(QUICK_V2, max_steps=15)
    result = benchmark(["limp", "stiff"], ["passive", "self"], design, tmp_path, workers=2, progress=False)
    assert set(result.frame["env_id"]) <= {"BilateralPassive-v2", "BilateralPassiveAbduction-v2",
                                           "BilateralSelfMimic-v2", "BilateralSelfCooperative-v2"}
    assert set(result.frame["seed"]) == set(QUICK_V2.seeds)
    report = (tmp_path / "report.md").read_text()
    assert "the v2 patient" in report and "SeedSequence(20" in report and "score_v2.yaml" in report
    for family in ("passive", "self"):
        figure = tmp_path / "figures" / f"timeline_{family}.png"
        assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"### {family}: " in report
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert set(summary["families"]) == {"passive", "self"}


def test_the_v2_families_alternate_their_two_exercises_evenly():
    for family in ("passive", "active", "self"):
        ids = [e.env_id for e in family_episodes("stiff", family, FULL_V2)]
        first, second = (ids.count(i) for i in sorted(set(ids)))
        assert first == second == len(ids) // 2
        quick = {e.env_id for e in family_episodes("stiff", family, QUICK_V2)}
        assert len(quick) == 2


def test_a_checkpoint_of_another_start_or_population_is_refused(tmp_path):
    from engine.workers import Workers

    episodes = [ss.TrainingEpisode("BilateralSelfMimic-v2", "S1", 7, 1000)]
    with Workers(1) as pool:
        ss.run_cma(pool, "self", "best_fixed", np.zeros(6), ss.Budget(popsize=2, generations=1), tmp_path,
                   lambda _: None, episodes)
        with pytest.raises(ValueError, match="popsize"):
            ss.run_cma(pool, "self", "best_fixed", np.zeros(6), ss.Budget(popsize=3, generations=2), tmp_path,
                       lambda _: None, episodes)
        with pytest.raises(ValueError, match="x0"):
            ss.run_cma(pool, "self", "best_fixed", np.full(6, 0.5), ss.Budget(popsize=2, generations=2), tmp_path,
                       lambda _: None, episodes)
