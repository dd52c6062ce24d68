"""The fuzzy inference of paper 000 (Table 1, eq. (6), Fig. 4) and the baseline gain schedulers."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import yaml

from bilateral_env.config import ConfigError, config_path, load_yaml
from bilateral_env.layout import ACTION_SIZE, OBS_SIZE, gains_from_action, obs_slice
from controllers.baselines import (
    FixedGainAdmittance,
    FuzzyGainScheduler,
    StiffPositionControl,
)
from controllers.fuzzy import (
    DEFUZZIFICATIONS,
    LABELS,
    RULE_OUTPUT_INDEX,
    RULE_TABLE,
    FuzzyConfig,
    FuzzyInference,
    MembershipConfig,
)
from controllers.registry import make_policy

# Table 1 of paper 000 as printed (rows EC, columns E, both NL..PL), transcribed independently of the
# constant in controllers/fuzzy.py.
PAPER_TABLE_1 = """
NL  PL PL PL PL PM O  O
NM  PL PL PL PL PM O  O
NS  PM PM PM PM O  NS NS
O   PM PM PS O  NS NM NM
PS  PS PS O  NM NM NM NM
PM  O  O  NM NL NL NL NL
PL  O  O  NM NL NL NL NL
"""
TABLE_1_CELLS = [(ec, e, row.split()[1 + e_index])
                 for ec, row in zip(LABELS, PAPER_TABLE_1.strip().splitlines(), strict=True)
                 for e_index, e in enumerate(LABELS)]

CONFIG = FuzzyConfig.load()


def paper_outputs(action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The fuzzy outputs U of an action, through 000 Fig. 3's linear map about B0, K0 (configs/fuzzy.yaml
    output_scales) undone from the env's gains: (U for delta B, U for delta K), each (2, 3)."""
    from bilateral_env.admittance import AdmittanceConfig

    adm, scales = AdmittanceConfig.load(), CONFIG.output_scales
    damping, stiffness = adm.gains(*gains_from_action(action))
    return ((damping - adm.damping_nominal) / scales.damping, (stiffness - adm.stiffness_nominal) / scales.stiffness)
CENTRES = np.array(CONFIG.u.centres)
NARROW_SIGMA = 0.03  # neighbours at 1/3 then have membership exp(-61.7): each cell fires one rule


def with_mode(mode: str, config: FuzzyConfig = CONFIG, **changes) -> FuzzyInference:
    return FuzzyInference(dataclasses.replace(config, defuzzification=mode, **changes))


def narrow_config() -> FuzzyConfig:
    narrow = MembershipConfig(centres=CONFIG.u.centres, sigmas=(NARROW_SIGMA,) * len(LABELS))
    return dataclasses.replace(CONFIG, e=narrow, ec=narrow, u=narrow, centroid_resolution=2001)


def random_inputs(n: int, seed: int, spread: float = 1.5) -> tuple[np.ndarray, np.ndarray]:
    """Uniform on [-spread, spread]^2, so about a third of the pairs are saturated."""
    rng = np.random.default_rng(seed)
    return rng.uniform(-spread, spread, n), rng.uniform(-spread, spread, n)


# ---------------------------------------------------------------- Table 1


def test_rule_table_constant_is_table_1():
    printed_rows = [row.split() for row in PAPER_TABLE_1.strip().splitlines()]
    assert tuple(tuple(row[1:]) for row in printed_rows) == RULE_TABLE
    assert [row[0] for row in printed_rows] == list(LABELS)


@pytest.mark.parametrize(("ec", "e", "expected"), TABLE_1_CELLS)
def test_each_cell_of_table_1_weighted_average(ec, e, expected):
    # With narrow sets only the cell's own rule fires at the centres, so eq. (6) returns its output
    # set's centre (NL = -1 ... PL = +1).
    inference = with_mode("weighted_average", narrow_config())
    u = inference.infer(CENTRES[LABELS.index(e)], CENTRES[LABELS.index(ec)])
    assert u == pytest.approx(CENTRES[LABELS.index(expected)], abs=1e-12)


@pytest.mark.parametrize(("ec", "e", "expected"), TABLE_1_CELLS)
def test_each_cell_of_table_1_centroid(ec, e, expected):
    # The centroid of one unclipped Gaussian is its centre, except at the universe edges, where the
    # set is cut in half and its centroid is 1 - sigma sqrt(2 / pi) from the edge.
    inference = with_mode("centroid", narrow_config())
    u = inference.infer(CENTRES[LABELS.index(e)], CENTRES[LABELS.index(ec)])
    centre = CENTRES[LABELS.index(expected)]
    edge_shift = NARROW_SIGMA * math.sqrt(2 / math.pi) if abs(centre) == 1.0 else 0.0
    assert u == pytest.approx(centre - math.copysign(edge_shift, centre), abs=1e-5)  # grid step 1e-3


@pytest.mark.parametrize("mode", DEFUZZIFICATIONS)
def test_shipped_sets_keep_each_cell_nearest_its_label(mode):
    # With the shipped, overlapping sets the neighbours pull the output, but never past halfway to
    # another label. The centroid cannot reach +-1 (the edge sets are cut in half), so there the PL
    # and NL cells must only lie beyond PM and NM.
    u = with_mode(mode).infer(CENTRES[None, :], CENTRES[:, None])  # (EC, E)
    nearest = np.abs(u[..., None] - CENTRES).argmin(axis=-1)
    interior = ~np.isin(RULE_OUTPUT_INDEX, (0, len(LABELS) - 1)) if mode == "centroid" else np.s_[:]
    np.testing.assert_array_equal(nearest[interior], RULE_OUTPUT_INDEX[interior])
    if mode == "centroid":
        edge_sign = np.sign(CENTRES[RULE_OUTPUT_INDEX[~interior]])
        assert np.all(u[~interior] * edge_sign > CENTRES[-2])


def test_table_1_is_antisymmetric_and_uses_every_label():
    flipped = len(LABELS) - 1 - RULE_OUTPUT_INDEX[::-1, ::-1]
    np.testing.assert_array_equal(flipped, RULE_OUTPUT_INDEX)
    assert set(RULE_OUTPUT_INDEX.ravel()) == set(range(len(LABELS)))


# ---------------------------------------------------------------- symmetry, range, monotonicity


@pytest.mark.parametrize("mode", DEFUZZIFICATIONS)
def test_output_is_exactly_antisymmetric(mode):
    e, ec = random_inputs(2000, seed=1)
    inference = with_mode(mode)
    np.testing.assert_array_equal(inference.infer(-e, -ec), -inference.infer(e, ec))


@pytest.mark.parametrize("mode", DEFUZZIFICATIONS)
def test_zero_input_gives_exactly_zero(mode):
    assert with_mode(mode).infer(0.0, 0.0) == 0.0


@pytest.mark.parametrize("mode", DEFUZZIFICATIONS)
def test_output_stays_within_the_universe(mode):
    e, ec = random_inputs(5000, seed=2, spread=3.0)
    u = with_mode(mode).infer(e, ec)
    assert u.min() >= -1.0 and u.max() <= 1.0
    assert u.max() > 0.85 and u.min() < -0.85  # the extremes of Table 1 are reached


@pytest.mark.parametrize("mode", DEFUZZIFICATIONS)
def test_monotone_where_table_1_is_strictly_monotone(mode):
    # Table 1 never increases along E or EC. Between two centres whose cells differ, U must fall
    # strictly; on plateaus (equal cells) the Gaussian overlap leaves a ripple, bounded here.
    inference = with_mode(mode)
    table = RULE_OUTPUT_INDEX
    checked = 0
    for i in range(len(LABELS)):
        for j in range(len(LABELS) - 1):
            segment = np.linspace(CENTRES[j], CENTRES[j + 1], 101)
            along_e = np.diff(inference.infer(segment, CENTRES[i]))
            along_ec = np.diff(inference.infer(CENTRES[i], segment))
            for steps, strict in ((along_e, table[i, j] > table[i, j + 1]),
                                  (along_ec, table[j, i] > table[j + 1, i])):
                if strict:
                    assert steps.max() < 0.0
                    checked += 1
                else:
                    assert steps.max() < 2e-3
    assert checked == 40  # strictly falling steps of Table 1: 16 along rows, 24 along columns


def test_inputs_beyond_the_universe_saturate_to_its_edge():
    inference = FuzzyInference(CONFIG)
    far = np.array([1.0 + 1e-9, 1.5, 10.0, 1e6])
    np.testing.assert_array_equal(inference.infer(far, 0.2), inference.infer(1.0, 0.2))
    np.testing.assert_array_equal(inference.infer(-far, far), inference.infer(-1.0, 1.0))
    assert inference.infer(1.5, 0.0) != inference.infer(0.99, 0.0)


# ---------------------------------------------------------------- independent implementations


def eq6_loop(config: FuzzyConfig, e: float, ec: float) -> float:
    """Paper 000 eq. (6) written out rule by rule: U = sum W_i B_i / sum W_i, W_i = min(mu_E, mu_EC)."""
    def mu(mf: MembershipConfig, label: str, x: float) -> float:
        k = LABELS.index(label)
        return math.exp(-((x - mf.centres[k]) ** 2) / (2 * mf.sigmas[k] ** 2))

    e, ec = min(max(e, -1.0), 1.0), min(max(ec, -1.0), 1.0)
    numerator = denominator = 0.0
    for ec_label, row in zip(LABELS, RULE_TABLE, strict=True):
        for e_label, out_label in zip(LABELS, row, strict=True):
            w = min(mu(config.e, e_label, e), mu(config.ec, ec_label, ec))
            numerator += w * config.u.centres[LABELS.index(out_label)]
            denominator += w
    return numerator / denominator


def test_weighted_average_matches_a_loop_over_eq_6():
    e, ec = random_inputs(500, seed=3)
    expected = [eq6_loop(CONFIG, a, b) for a, b in zip(e, ec, strict=True)]
    np.testing.assert_allclose(with_mode("weighted_average").infer(e, ec), expected, rtol=0, atol=1e-13)


def test_centroid_matches_scikit_fuzzy():
    pytest.importorskip("skfuzzy")
    from controllers.skfuzzy_crosscheck import build_skfuzzy_simulation, skfuzzy_infer

    # scikit-fuzzy inserts the points where each set is clipped into its output universe; this
    # implementation integrates the grid as it is. The two differ by O(step^2): 3e-6 at the shipped
    # 1001 points, 2e-7 at the 4001 used here.
    config = dataclasses.replace(CONFIG, defuzzification="centroid", centroid_resolution=4001)
    e, ec = random_inputs(1200, seed=4)
    edges = np.array([-1.0, 1.0, -7.0, 7.0, 0.0, 1.0, -1.0])
    e, ec = np.concatenate([e, edges]), np.concatenate([ec, edges[::-1]])
    reference = skfuzzy_infer(build_skfuzzy_simulation(config), e, ec)
    assert np.mean(np.abs(e) > 1) > 0.25 and np.mean(np.abs(ec) > 1) > 0.25
    np.testing.assert_allclose(FuzzyInference(config).infer(e, ec), reference, rtol=0, atol=1e-6)


def test_shipped_centroid_resolution_is_within_1e_5_of_scikit_fuzzy():
    pytest.importorskip("skfuzzy")
    from controllers.skfuzzy_crosscheck import build_skfuzzy_simulation, skfuzzy_infer

    config = dataclasses.replace(CONFIG, defuzzification="centroid")
    e, ec = random_inputs(200, seed=5)
    reference = skfuzzy_infer(build_skfuzzy_simulation(config), e, ec)
    np.testing.assert_allclose(FuzzyInference(config).infer(e, ec), reference, rtol=0, atol=1e-5)


# ---------------------------------------------------------------- shapes and batches


@pytest.mark.parametrize("mode", DEFUZZIFICATIONS)
def test_batch_equals_element_by_element_and_chunks_are_seamless(mode):
    inference = with_mode(mode)
    e, ec = random_inputs(20_000 if mode == "weighted_average" else 400, seed=6)
    batch = inference.infer(e, ec)  # more than one chunk in both modes
    singles = [inference.infer(a, b) for a, b in zip(e[:200], ec[:200], strict=True)]
    np.testing.assert_array_equal(batch[:200], singles)
    np.testing.assert_array_equal(batch[-300:], inference.infer(e[-300:], ec[-300:]))


def test_shapes_broadcast():
    inference = FuzzyInference(CONFIG)
    e = np.linspace(-1, 1, 6).reshape(2, 3)
    assert inference.infer(e, 0.25).shape == (2, 3)
    assert inference.infer(e, np.array([0.1, 0.2, 0.3])).shape == (2, 3)
    assert inference.infer(0.5, 0.5).shape == ()
    assert inference.infer(np.empty((0, 3)), 0.0).shape == (0, 3)
    np.testing.assert_array_equal(inference.infer(e, 0.25), inference.infer(e, np.full((2, 3), 0.25)))


def test_mismatched_shapes_are_refused_naming_them():
    with pytest.raises(ValueError, match=r"\(2, 3\) and \(4,\)"):
        FuzzyInference(CONFIG).infer(np.zeros((2, 3)), np.zeros(4))


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_input_is_refused(bad):
    inference = FuzzyInference(CONFIG)
    with pytest.raises(ValueError, match="ec contains NaN or inf"):
        inference.infer(np.zeros(3), np.array([0.0, bad, 0.0]))
    with pytest.raises(ValueError, match="e contains NaN or inf"):
        inference.infer(bad, 0.0)


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
def test_huge_finite_input_is_accepted_and_saturated():
    inference = FuzzyInference(CONFIG)
    assert inference.infer(1e300, -1e300) == inference.infer(1.0, -1.0)


# ---------------------------------------------------------------- configuration


def write_config(tmp_path, data) -> str:
    path = tmp_path / "fuzzy.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


def test_shipped_config_values():
    assert CONFIG.defuzzification == "weighted_average"
    assert CONFIG.e.centres == pytest.approx(np.linspace(-1, 1, 7))
    assert CONFIG.input_ranges.master.force_n == 30.0 and CONFIG.input_ranges.slave.force_n == 20.0
    # Neighbouring sets cross at membership 0.5 (stated assumption in configs/fuzzy.yaml).
    half_spacing = 1 / 6
    assert math.exp(-half_spacing**2 / (2 * CONFIG.e.sigmas[0] ** 2)) == pytest.approx(0.5, abs=1e-4)


def test_unknown_defuzzification_is_refused_naming_it(tmp_path):
    with pytest.raises(ValueError, match="'center_of_sums'"):
        dataclasses.replace(CONFIG, defuzzification="center_of_sums")
    data, _ = shipped_config_section(())
    data["defuzzification"] = "mean_of_maxima"
    with pytest.raises(ConfigError, match="'mean_of_maxima'"):
        FuzzyConfig.load(write_config(tmp_path, data))


def shipped_config_section(path: tuple[str, ...]) -> tuple[dict, dict]:
    """The shipped YAML as data, and its section at ``path`` (to edit in place)."""
    data = load_yaml(config_path("fuzzy.yaml"))
    section = data
    for key in path:
        section = section[key]
    return data, section


@pytest.mark.parametrize(("path", "bad_key"), [((), "centroid_resolutoin"), (("e",), "sigma"),
                                                (("input_ranges", "slave"), "force")])
def test_misspelt_key_is_refused_naming_it(tmp_path, path, bad_key):
    data, section = shipped_config_section(path)
    section[bad_key] = 1.0
    with pytest.raises(ConfigError, match=f"unknown key.*'{bad_key}'"):
        FuzzyConfig.load(write_config(tmp_path, data))


@pytest.mark.parametrize(("path", "key"), [((), "input_ranges"), (("u",), "centres"),
                                           (("input_ranges", "master"), "dforce_n_per_s")])
def test_missing_key_is_refused_naming_it(tmp_path, path, key):
    data, section = shipped_config_section(path)
    del section[key]
    with pytest.raises(ConfigError, match=f"missing key '{key}'"):
        FuzzyConfig.load(write_config(tmp_path, data))


def test_inconsistent_sets_are_refused():
    with pytest.raises(ConfigError, match="strictly increasing"):
        MembershipConfig(centres=(0, -0.5, 0.1, 0.2, 0.3, 0.4, 0.5), sigmas=(0.1,) * 7)
    with pytest.raises(ConfigError, match="expected 7 values"):
        MembershipConfig(centres=(-1, 0, 1), sigmas=(0.1,) * 3)
    too_narrow = MembershipConfig(centres=CONFIG.e.centres, sigmas=(0.005,) * 7)
    with pytest.raises(ConfigError, match="e: some inputs in \\[-1, 1\\] fire no set"):
        FuzzyInference(dataclasses.replace(CONFIG, e=too_narrow))
    with pytest.raises(ConfigError, match="centroid_resolution"):
        dataclasses.replace(CONFIG, centroid_resolution=11)


# ---------------------------------------------------------------- baseline policies


def observation(master_force=(0, 0, 0), master_dforce=(0, 0, 0), slave_force=(0, 0, 0),
                slave_dforce=(0, 0, 0)) -> np.ndarray:
    obs = np.zeros(OBS_SIZE)
    for arm, field, value in (("master", "force", master_force), ("master", "dforce", master_dforce),
                              ("slave", "force", slave_force), ("slave", "dforce", slave_dforce)):
        obs[obs_slice(arm, field)] = value
    return obs


def test_fuzzy_scheduler_keeps_nominal_gains_without_force():
    action, state = FuzzyGainScheduler().predict(observation(), state="kept")
    assert action.dtype == np.float32 and action.shape == (ACTION_SIZE,)
    np.testing.assert_allclose(np.concatenate(paper_outputs(action)), 0.0, atol=1e-5)   # B0 and K0
    assert state == "kept"


def test_fuzzy_scheduler_yields_to_a_steady_push_in_either_direction():
    scheduler = FuzzyGainScheduler()
    push_x, _ = scheduler.predict(observation(master_force=(15.0, 0, 0)))
    push_minus_x, _ = scheduler.predict(observation(master_force=(-15.0, 0, 0)))
    np.testing.assert_array_equal(push_x, push_minus_x)
    u_damping, u_stiffness = paper_outputs(push_x)
    expected = FuzzyInference(CONFIG).infer(15.0 / CONFIG.input_ranges.master.force_n, 0.0)
    assert expected < -0.3  # Table 1: E = PS..PM, EC = O gives NS..NM: the robot yields
    np.testing.assert_allclose(u_damping[0], [expected, 0, 0], atol=1e-5)
    np.testing.assert_allclose(u_damping, u_stiffness, atol=1e-5)
    np.testing.assert_allclose(u_damping[1], 0.0, atol=1e-5)


def test_fuzzy_scheduler_yields_more_to_a_growing_push_and_stiffens_on_release():
    scheduler = FuzzyGainScheduler()

    def u_slave_y(force, dforce):
        action, _ = scheduler.predict(observation(slave_force=(0, force, 0), slave_dforce=(0, dforce, 0)))
        return paper_outputs(action)[1][1, 1]

    ranges = CONFIG.input_ranges.slave
    rate = 2.0 / 3.0 * ranges.dforce_n_per_s   # EC at PM / NM
    steady, growing, released = u_slave_y(-8.0, 0.0), u_slave_y(-8.0, -rate), u_slave_y(-8.0, rate)
    assert growing < steady < 0.0 < released
    # The slave uses its own ranges (configs/fuzzy.yaml input_ranges.slave).
    expected = FuzzyInference(CONFIG).infer(8.0 / ranges.force_n, rate / ranges.dforce_n_per_s)
    assert growing == pytest.approx(expected, abs=1e-5)


@pytest.mark.parametrize("name", ["fuzzy", "fixed", "stiff"])
def test_policies_batch_equals_rows_and_stays_in_bounds(name):
    rng = np.random.default_rng(7)
    obs = rng.normal(0.0, 40.0, (64, OBS_SIZE))
    policy = make_policy(name)
    batch, _ = policy.predict(obs)
    assert batch.shape == (64, ACTION_SIZE) and batch.dtype == np.float32
    assert np.all(np.abs(batch) <= 1.0)
    np.testing.assert_array_equal(batch, np.stack([policy.predict(row)[0] for row in obs]))


def test_fixed_and_stiff_actions():
    """'fixed' holds the paper's B0, K0 (configs/admittance.yaml) for every observation; 'stiff' is U = +1."""
    from bilateral_env.admittance import AdmittanceConfig

    adm = AdmittanceConfig.load()
    obs = np.zeros((3, OBS_SIZE))
    fixed = FixedGainAdmittance().predict(obs)[0]
    assert fixed.shape == (3, ACTION_SIZE)
    damping, stiffness = adm.gains(*gains_from_action(fixed))
    np.testing.assert_allclose(damping, adm.damping_nominal, rtol=1e-5)
    np.testing.assert_allclose(stiffness, adm.stiffness_nominal, rtol=1e-5)
    np.testing.assert_array_equal(StiffPositionControl().predict(obs[0])[0], np.ones(ACTION_SIZE))


@pytest.mark.parametrize("name", ["fuzzy", "fixed", "stiff"])
def test_policies_refuse_a_wrong_observation_size(name):
    with pytest.raises(ValueError, match=str(OBS_SIZE)):
        make_policy(name).predict(np.zeros(OBS_SIZE - 1))


def test_make_policy_lists_valid_names():
    assert isinstance(make_policy("fuzzy"), FuzzyGainScheduler)
    valid = r"\['best_fixed', 'fixed', 'fuzzy', 'limp', 'nominal', 'oracle', 'stiff'\]"
    with pytest.raises(ValueError, match=r"'rigid'.*" + valid):
        make_policy("rigid")
