"""The shared metrics on synthetic signals with known answers, and the paper tables' transcription."""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchmarks.reports import paper_values
from bilateral_env import metrics, movement, score
from bilateral_env.config import ConfigError, config_path, from_mapping, load_yaml
from engine import stats

DT = 0.1
T = 200


@pytest.fixture(scope="module")
def cfg() -> score.ScoreConfig:
    return score.load_score_config()


def _line(n: int = T) -> np.ndarray:
    """A slow straight-line path along x, (n, 3), m."""
    p = np.zeros((n, 3))
    p[:, 0] = 0.02 * np.arange(n) * DT
    return p


def perfect_record(n: int = T, protocol: str = "active") -> dict:
    """A record in which everything tracks exactly, no force is needed and DT has no jerk.

    The hand is held at one point: with the robots at rest before the first sample
    (:func:`score.backward_jerk`), only a motionless DT is free of jerk.
    """
    path = np.tile([0.4, -0.2, 0.1], (n, 1))
    both = np.stack([path, path], axis=1)
    q = np.outer(np.sin(np.arange(n) * DT), np.ones(4))
    return {"t": np.arange(n) * DT, "reference": path.copy(), "desired": path.copy(), "master": path.copy(),
            "slave_mapped": path.copy(), "force": np.zeros((n, 2, 3)), "intended": both.copy(),
            "velocity": np.zeros((n, 2, 3)), "arm_q_affected": q.copy(), "arm_q_unaffected": q.copy(),
            "safety_stop": None, "protocol": protocol, "n_nominal": n}


# ------------------------------------------------------------------------------ paper 000 criteria

def test_constant_offset_gives_rms_equal_max_equal_offset():
    a = _line()
    b = a + np.array([0.003, 0.004, 0.0])  # 5 mm Euclidean offset
    stats = metrics.error_stats_mm(a, b)
    assert stats["rms"] == pytest.approx(5.0, abs=1e-9)
    assert stats["max"] == pytest.approx(5.0, abs=1e-9)


def test_sine_error_rms_is_amplitude_over_sqrt2_and_max_is_amplitude():
    t = np.arange(1000) * 0.01  # exactly 10 periods of 1 Hz
    a = np.zeros((1000, 3))
    b = np.zeros((1000, 3))
    b[:, 2] = 0.002 * np.sin(2 * np.pi * t + 0.3)
    stats = metrics.error_stats_mm(a, b)
    assert stats["rms"] == pytest.approx(2.0 / math.sqrt(2), rel=1e-9)
    assert stats["max"] == pytest.approx(2.0, rel=1e-3)


def test_delayed_copy_of_a_ramp_has_error_speed_times_delay():
    v, delay_steps = 0.05, 3  # 50 mm/s, delayed by 0.3 s -> 15 mm behind
    t = np.arange(100) * DT
    desired = np.zeros((100, 3))
    desired[:, 1] = v * t
    master = np.zeros((100, 3))
    master[delay_steps:, 1] = desired[:-delay_steps, 1]
    stats = metrics.master_error_mm(desired[delay_steps:], master[delay_steps:])
    assert stats["rms"] == pytest.approx(15.0, rel=1e-9)
    assert stats["max"] == pytest.approx(15.0, rel=1e-9)


def test_no_reference_has_no_deviation():
    assert metrics.trajectory_deviation_mm(None, _line()) is None
    rec = perfect_record(protocol="self_mimic")
    rec["reference"] = None
    out = metrics.episode_metrics(rec)
    assert math.isnan(out["deviation_rms_mm"]) and math.isnan(out["deviation_max_mm"])
    assert out["master_rms_mm"] == 0.0


# ------------------------------------------------------------------------------------ correlation

def test_perfect_linear_correlation_has_r_one_and_p_near_zero():
    x = np.linspace(0.2, 1.7, 10)
    table = stats.pearson_table({"a": x, "b": 3 * x + 1, "c": -x}, criteria=("a", "b", "c"))
    assert table.at("a", "b")[0] == pytest.approx(1.0, abs=1e-12)
    assert table.at("a", "b")[1] < 1e-12
    assert table.at("a", "c")[0] == pytest.approx(-1.0, abs=1e-12)
    np.testing.assert_array_equal(np.diag(table.r), 1.0)
    np.testing.assert_array_equal(table.r, table.r.T)


@pytest.mark.parametrize("exercise", ["flexion_extension", "abduction_adduction"])
def test_table_10_is_pearson_of_the_rms_columns_of_tables_6_and_7(exercise):
    source = paper_values.TABLE_10_SOURCE[exercise]
    data = {c: source.column(c) for c in paper_values.TABLE_10_CRITERIA}
    table = stats.pearson_table(data, paper_values.TABLE_10_CRITERIA)
    # The rows are rounded to 0.01 mm, so r from them may differ from the paper's by a little more
    # than its own rounding (abduction/adduction M-S vs D: 0.86499 here, 0.87 printed).
    np.testing.assert_allclose(table.r, paper_values.TABLE_10[exercise], atol=0.006)
    assert (table.p[~np.eye(3, dtype=bool)] < 0.05).all()  # "very strong" and significant (000 V.B)


def test_pearson_table_refuses_constant_and_too_few_subjects():
    with pytest.raises(ValueError, match="b: constant"):
        stats.pearson_table({"a": [1.0, 2.0, 3.0], "b": [1.0, 1.0, 1.0]}, criteria=("a", "b"))
    with pytest.raises(ValueError, match="at least 3"):
        stats.pearson_table({"a": [1.0, 2.0], "b": [1.0, 3.0]}, criteria=("a", "b"))


# ------------------------------------------------------------------------ effort, jerk and speed

def test_work_of_a_constant_force_over_a_known_displacement():
    n = 21  # 2 s at 10 Hz: the handle moves 0.2 m along x at 0.1 m/s
    force = np.tile([5.0, 3.0, 0.0], (n, 1))  # y component does no work
    velocity = np.tile([0.1, 0.0, 0.0], (n, 1))
    work = metrics.mechanical_work(force, velocity, DT)
    assert work["total"] == pytest.approx(5.0 * 0.2, rel=1e-12)
    assert work["negative"] == 0.0
    backwards = metrics.mechanical_work(force, -velocity, DT)
    assert backwards["total"] == pytest.approx(-1.0, rel=1e-12)
    assert backwards["positive"] == 0.0


def test_interaction_effort_per_arm():
    force = np.zeros((11, 2, 3))
    force[:, 0] = [3.0, 4.0, 0.0]  # |f| = 5 N on the master
    force[5, 1] = [0.0, 0.0, -12.0]  # a single 12 N push on the slave
    out = metrics.interaction_effort(force, np.zeros_like(force), DT)
    assert out["force_master_mean_n"] == pytest.approx(5.0)
    assert out["force_master_peak_n"] == pytest.approx(5.0)
    assert out["force_slave_mean_n"] == pytest.approx(12.0 / 11)
    assert out["force_slave_peak_n"] == pytest.approx(12.0)
    assert out["work_master_j"] == 0.0


def test_jerk_of_a_cubic_is_exact_and_of_a_quartic_is_at_the_stencil_midpoint():
    t = np.arange(30) * DT
    cubic = np.zeros((30, 3))
    cubic[:, 0] = 0.5 * t ** 3 - t ** 2 + 0.1 * t  # jerk 3 m/s^3
    jerk = score.backward_jerk(cubic, DT)
    np.testing.assert_allclose(jerk[3:, 0], 3.0, rtol=1e-7)
    quartic = np.zeros((30, 3))
    quartic[:, 2] = 0.25 * t ** 4  # jerk 6 t, the backward difference gives it at t - 1.5 dt
    jerk = score.backward_jerk(quartic, DT)
    np.testing.assert_allclose(jerk[3:, 2], 6.0 * (t[3:] - 1.5 * DT), rtol=1e-7, atol=1e-9)


def test_jerk_before_the_start_assumes_rest():
    step = np.zeros((6, 3))
    step[:, 1] = 0.001  # a trajectory already 1 mm away: constant, so no jerk at all
    np.testing.assert_array_equal(score.backward_jerk(step, DT), 0.0)
    jump = np.zeros((6, 3))
    jump[1:, 1] = 0.001  # a 1 mm jump in one 100 ms step: 1 m/s^3 (configs/score.yaml)
    assert score.backward_jerk(jump, DT)[1, 1] == pytest.approx(1.0)


def test_speed_stats_peak_and_fraction_above_the_safe_bound():
    velocity = np.zeros((10, 3))
    velocity[:4, 0] = 0.2
    velocity[4, 1] = 0.5
    out = metrics.speed_stats(velocity, safe_speed=0.15)
    assert out["peak_m_s"] == pytest.approx(0.5)
    assert out["frac_above_safe"] == pytest.approx(0.5)


# ---------------------------------------------------------------- paper 002 measures (eqs. 56-63)

def test_five_point_velocity_is_exact_on_a_quartic():
    dt = 0.01
    t = np.arange(50) * dt
    q = np.column_stack([1 - 2 * t + 3 * t ** 2 - t ** 3 + 0.5 * t ** 4, t])
    expected = np.column_stack([-2 + 6 * t - 3 * t ** 2 + 2 * t ** 3, np.ones_like(t)])
    np.testing.assert_allclose(movement.five_point_velocity(q, dt), expected[2:-2], rtol=1e-9, atol=1e-9)


def test_five_point_acceleration_is_exact_on_a_quintic():
    dt = 0.01
    t = np.arange(50) * dt
    q = (t ** 5 - t ** 4 + 2 * t ** 2)[:, None]
    expected = (20 * t ** 3 - 12 * t ** 2 + 4)[:, None]
    np.testing.assert_allclose(movement.five_point_acceleration(q, dt), expected[2:-2], rtol=1e-6, atol=1e-6)


def test_movement_measures_proportions_and_intensity():
    dt = 0.25  # binary-exact samples, so the acceleration stencil gives exactly 0
    t = np.arange(401) * dt
    # Joint 0 moves at 1 rad/s, joint 1 at 3 rad/s, joint 2 is still (constant velocity: RMS = speed).
    q = np.column_stack([t, -3 * t, np.full_like(t, 0.5)])
    out = movement.movement_training_measures(q, dt)
    np.testing.assert_allclose(out["vel_rms"], [1.0, 3.0, 0.0], atol=1e-9)   # eq. (60)
    np.testing.assert_allclose(out["vel_proportions"], [0.25, 0.75, 0.0], atol=1e-12)  # eq. (62)
    assert out["vel_proportions"].sum() == pytest.approx(1.0)                # eq. (57)
    assert out["vel_intensity"] == pytest.approx(4.0 / 3)                    # eq. (63)
    np.testing.assert_array_equal(out["acc_rms"], 0.0)                       # eq. (61)
    assert np.isnan(out["acc_proportions"]).all()                            # 0/0: nothing accelerates


def test_movement_measures_of_a_sine_have_rms_amplitude_times_omega_over_sqrt2():
    dt = 0.01
    omega = 2 * np.pi * 0.5
    t = np.arange(-2, 1002) * dt  # 2 extra samples each side: the stencil outputs cover 0..9.99 s
    q = (0.3 * np.sin(omega * t))[:, None]
    out = movement.movement_training_measures(q, dt)
    assert out["vel_rms"][0] == pytest.approx(0.3 * omega / math.sqrt(2), rel=1e-4)
    assert out["acc_rms"][0] == pytest.approx(0.3 * omega ** 2 / math.sqrt(2), rel=1e-4)


def test_movement_measures_need_five_samples():
    with pytest.raises(ValueError, match="at least 5 samples"):
        movement.movement_training_measures(np.zeros((4, 7)), 0.01)


# --------------------------------------------------------------------------------- the score

def _step_by_step(cfg, rec, family="active"):
    """The reward as the env accumulates it: per step, from that step's sample and the handles' history."""
    total, terms_sum = 0.0, dict.fromkeys(score.TERMS, 0.0)
    n = len(rec["t"])
    for i in range(n):
        window = slice(max(0, i - 3), i + 1)
        jerk = [np.linalg.norm(score.backward_jerk(rec[key][window], DT)[-1]) for key in ("master", "slave_mapped")]
        reference = None if rec["reference"] is None else rec["reference"][i]
        errors = score.step_errors(reference=reference, master=rec["master"][i], slave_mapped=rec["slave_mapped"][i],
                                     intended=rec["intended"][i], force=rec["force"][i], jerk=jerk)
        stopped = rec["safety_stop"] is not None and i == n - 1
        terms = score.step_reward_terms(cfg, family, {k: float(v) for k, v in errors.items()},
                                          n_nominal=rec["n_nominal"], step=i + 1, stopped=stopped)
        total += sum(terms.values())
        for k, v in terms.items():
            terms_sum[k] += v
    return total, terms_sum


def noisy_record(seed: int = 0, n: int = T) -> dict:
    rng = np.random.default_rng(seed)
    rec = perfect_record(n)
    rec["master"] = rec["desired"] + rng.normal(0, 0.0005, (n, 3))
    rec["slave_mapped"] = rec["master"] + rng.normal(0, 0.0007, (n, 3))
    rec["desired"] = rec["desired"] + np.cumsum(rng.normal(0, 1e-5, (n, 3)), axis=0)
    rec["force"] = rng.normal(0, 4.0, (n, 2, 3))
    rec["intended"] = rec["intended"] + rng.normal(0, 0.004, (n, 2, 3))
    rec["velocity"] = rng.normal(0, 0.1, (n, 2, 3))
    rec["n_nominal"] = n + 20
    return rec


@pytest.mark.parametrize("stop", [None, "force_limit"])
@pytest.mark.parametrize("protocol", ["passive", "active", "self_mimic"])
def test_step_rewards_sum_to_the_episode_score(cfg, stop, protocol):
    """The env's per-step decomposition (step_errors, step_reward_terms) sums to episode_score, per family."""
    rec = noisy_record()
    rec["safety_stop"], rec["protocol"] = stop, protocol
    if protocol == "self_mimic":
        rec["reference"] = None
    total, terms_sum = _step_by_step(cfg, rec, score.family_of(protocol))
    out = metrics.series_score(rec, cfg)
    assert total == pytest.approx(out["score"], abs=1e-12)
    for term in score.TERMS:
        assert terms_sum[term] == pytest.approx(out[f"score_{term}"], abs=1e-12)
    assert out["score"] < 0.0


def test_perfect_complete_episode_scores_zero(cfg):
    out = metrics.series_score(perfect_record(), cfg)
    assert out["score"] == 0.0
    for term in score.ERROR_TERMS:
        assert out[f"metric_{term}_{score.ERROR_UNITS[term]}"] == 0.0


def test_a_stop_forfeits_every_step_not_reached_at_the_stop_cost(cfg):
    rec = perfect_record(n=50)
    rec["n_nominal"] = 100
    rec["safety_stop"] = "speed_limit"
    out = metrics.episode_metrics(rec) | metrics.series_score(rec, cfg)
    assert out["safety_stops"] == 1 and out["safety_stop_reason"] == "speed_limit"
    assert out["score_stop"] == pytest.approx(-cfg.stop_cost * 50 / 100, abs=1e-12)
    assert out["score"] == pytest.approx(-cfg.stop_cost * 0.5, abs=1e-12)   # no error otherwise


def test_a_stop_at_the_first_step_is_scored(cfg):
    rec = perfect_record(n=1)
    rec["n_nominal"] = 10
    rec["safety_stop"] = "force_limit"
    out = metrics.episode_metrics(rec) | metrics.series_score(rec, cfg)
    assert out["score"] == pytest.approx(-cfg.stop_cost * 9 / 10, abs=1e-12)
    assert math.isnan(out["affected_vel_intensity_deg_s"])  # the 5-point stencils need 5 samples


def _cost_of(cfg, family, **errors):
    """An episode of one step with these errors (physical units): its cost, minus its score."""
    base = dict.fromkeys(score.ERROR_TERMS, 0.0) | errors
    return -score.episode_score(cfg, family, base, n_nominal=1, stopped=False)["score"]


@pytest.mark.parametrize("family", ["passive", "active", "self"])
def test_the_cost_is_linear_in_each_weighted_error(cfg, family):
    """No saturation (issue 11): each error costs w_i / scale_i per unit, however large it is."""
    weights = cfg.weights(family)
    for term, unit in score.ERROR_UNITS.items():
        scale = getattr(cfg.scales, f"{term}_{unit}")
        costs = [_cost_of(cfg, family, **{term: v * scale}) for v in (0.0, 1.0, 10.0, 100.0)]
        np.testing.assert_allclose(costs, np.array([0.0, 1.0, 10.0, 100.0]) * getattr(weights, term), rtol=1e-12)


def test_step_errors_are_the_handle_means_in_physical_units():
    """Known answers: a handle 3 mm and the other 5 mm off, forces of 4 N and 6 N, jerks 1 and 3 m/s^3."""
    ref = np.array([0.4, -0.2, 0.1])
    master, slave = ref + [0.003, 0, 0], ref + [0, 0.004, 0.003]
    errors = score.step_errors(reference=ref, master=master, slave_mapped=slave, intended=np.stack([ref, ref]),
                                 force=np.array([[4.0, 0, 0], [0, 0, -6.0]]), jerk=[1.0, 3.0])
    assert errors["tracking"] == pytest.approx(4.0) and errors["intention"] == pytest.approx(4.0)
    assert errors["master_slave"] == pytest.approx(np.linalg.norm([0.003, -0.004, -0.003]) * 1000)
    assert errors["force"] == pytest.approx(5.0) and errors["jerk"] == pytest.approx(2.0)
    no_reference = score.step_errors(reference=None, master=master, slave_mapped=slave,
                                       intended=np.stack([ref, ref]), force=np.zeros((2, 3)), jerk=[0.0, 0.0])
    assert no_reference["tracking"] == 0.0


def test_episode_longer_than_nominal_is_refused(cfg):
    rec = perfect_record(n=20)
    rec["n_nominal"] = 10
    with pytest.raises(ValueError, match="more than n_nominal = 10"):
        metrics.series_score(rec, cfg)


# ------------------------------------------------------------------------- the episode record

def test_episode_metrics_keys_and_values_on_a_known_episode(cfg):
    rec = perfect_record(n=101)
    rec["master"] = rec["desired"] + [0.0, 0.0, 0.002]
    rec["slave_mapped"] = rec["master"] + [0.001, 0.0, 0.0]
    rec["force"][:, 0] = [4.0, 0.0, 0.0]
    rec["velocity"][:, 0] = [0.05, 0.0, 0.0]
    rec["velocity"][:50, 1] = [0.0, 0.2, 0.0]
    out = metrics.episode_metrics(rec) | metrics.series_score(rec, cfg)
    assert out["master_rms_mm"] == pytest.approx(2.0)
    assert out["ms_max_mm"] == pytest.approx(1.0)
    assert out["deviation_rms_mm"] == pytest.approx(2.0)  # reference == desired here
    assert out["intention_master_rms_mm"] == pytest.approx(2.0)
    assert out["intention_slave_rms_mm"] == pytest.approx(math.hypot(2.0, 1.0))
    assert out["work_master_j"] == pytest.approx(4.0 * 0.05 * 10.0)
    assert out["affected_speed_frac_above_safe"] == pytest.approx(50 / 101)
    assert out["jerk_peak_m_s3"] == pytest.approx(0.0, abs=1e-9)
    assert out["safety_stops"] == 0 and out["protocol"] == "active"
    joint_keys = [k for k in out if k.startswith("affected_vel_proportion_q")]
    assert len(joint_keys) == 4
    assert sum(out[k] for k in joint_keys) == pytest.approx(1.0)


def test_mismatched_shapes_are_refused_naming_the_series():
    rec = perfect_record()
    rec["slave_mapped"] = rec["slave_mapped"][:-1]
    with pytest.raises(ValueError, match="slave_mapped"):
        metrics.episode_metrics(rec)
    with pytest.raises(ValueError, match=r"force: expected shape \(T, 2, 3\)"):
        metrics.interaction_effort(np.zeros((5, 3)), np.zeros((5, 2, 3)), DT)
    with pytest.raises(ValueError, match="different shapes"):
        metrics.error_stats_mm(np.zeros((5, 3)), np.zeros((6, 3)))


def test_nan_is_refused_naming_the_series_and_sample():
    rec = perfect_record()
    rec["force"][7, 1, 2] = np.nan
    with pytest.raises(ValueError, match=r"force: contains NaN or inf \(first at sample 7\)"):
        metrics.episode_metrics(rec)
    with pytest.raises(ValueError, match="jerk error: must be finite"):
        score.step_reward_terms(score.load_score_config(), "active", dict.fromkeys(score.ERROR_TERMS, 0.0)
                                  | {"jerk": math.inf}, n_nominal=10, step=1, stopped=False)


def test_missing_record_key_and_non_uniform_time_are_refused():
    rec = perfect_record()
    del rec["n_nominal"]
    with pytest.raises(ValueError, match="missing key.*n_nominal"):
        metrics.episode_metrics(rec)
    rec = perfect_record()
    rec["t"][10] += 0.05
    with pytest.raises(ValueError, match="t: samples must be uniformly spaced"):
        metrics.episode_metrics(rec)


# ---------------------------------------------------------------------------- the score config

def test_score_config_refuses_an_unknown_key_naming_it():
    data = load_yaml(config_path("score.yaml"))
    data["families"]["active"]["intentoin"] = data["families"]["active"].pop("intention")
    with pytest.raises(ConfigError, match="intentoin"):
        from_mapping(score.ScoreConfig, data)


def test_score_config_weights_must_sum_to_one():
    data = load_yaml(config_path("score.yaml"))
    data["families"]["self"]["jerk"] += 0.1
    with pytest.raises(ConfigError, match="family 'self' must sum to 1"):
        from_mapping(score.ScoreConfig, data)


def test_shipped_score_config_covers_every_family(cfg):
    from bilateral_env import FAMILIES

    assert set(cfg.families) == set(FAMILIES)
    for family in FAMILIES:
        assert sum(getattr(cfg.weights(family), t) for t in score.ERROR_TERMS) == pytest.approx(1.0)


# ---------------------------------------------------------------------- paper 000's tables 4-8

ALL_TABLES = list(paper_values.PAPER_TABLES.values())


@pytest.mark.parametrize("table", ALL_TABLES, ids=lambda t: t.source)
def test_transcribed_rows_reproduce_the_reported_means(table):
    for column in table.columns:
        mean = float(np.mean(table.column(column)))
        expected = paper_values.KNOWN_INCONSISTENCIES.get((table.source, column))
        if expected is not None:
            assert mean == pytest.approx(expected, abs=0.0005)
        else:
            assert mean == pytest.approx(table.reported_mean(column), abs=0.005 + 1e-9), column


@pytest.mark.parametrize("table", ALL_TABLES, ids=lambda t: t.source)
def test_reported_sd_is_the_population_sd_of_the_rows(table):
    for column in table.columns:
        sd = float(np.std(table.column(column)))  # ddof = 0
        assert sd == pytest.approx(table.reported_sd(column), abs=0.005 + 1e-9), column


def test_tables_match_the_reference_summary():
    # docs/reference.md's means (mm): RMS master, RMS M-S, max master, max M-S for each block.
    summary = {("passive", "flexion_extension"): (0.35, 0.49, 2.06, 2.31),
               ("passive", "abduction_adduction"): (0.34, 0.63, 2.37, 3.10),
               ("active", "flexion_extension"): (0.90, 1.15, 5.47, 6.70),
               ("active", "abduction_adduction"): (1.00, 1.05, 6.11, 6.73),
               ("self_mimic", "square"): (0.72, 0.87, 4.59, 5.18),
               ("self_cooperative", "square"): (0.81, 0.98, 5.15, 5.66)}
    for key, values in summary.items():
        table = paper_values.PAPER_TABLES[key]
        got = tuple(table.reported_mean(c) for c in ("master_rms_mm", "ms_rms_mm", "master_max_mm",
                                                       "ms_max_mm"))
        assert got == values, key


@pytest.mark.parametrize("weights", [(0.5, 0.5), (0.0, 1.0)])
@pytest.mark.parametrize("comfort", [None, 25.0])
@pytest.mark.parametrize("with_reference", [True, False])
def test_the_compiled_step_errors_equal_the_score_definition_bit_for_bit(weights, comfort, with_reference):
    """outputs.step_errors (one compiled call per env step) against score.step_errors with score.last_jerk
    (the definition, vectorised NumPy) on random steps: the same floats on this NumPy build (its einsum
    sums a 3-vector as the kernel does; scripts/rollout_fingerprint.py holds the rollouts), within 4 ulp
    on a build whose SIMD pairs the lanes otherwise."""
    from bilateral_env import outputs

    rng = np.random.default_rng(7)
    for _ in range(300):
        master, slave_mapped, reference = (rng.normal(0.0, 0.3, 3) for _ in range(3))
        intended = rng.normal(0.0, 0.3, (2, 3))
        force = rng.normal(0.0, 20.0, (2, 3))
        history = [rng.normal(0.0, 0.3, (2, 3)) for _ in range(4)]
        dt = 0.1
        signals = {"master": master, "slave_mapped": slave_mapped, "intended": intended, "force": force}
        compiled = outputs.step_errors(signals, history, reference if with_reference else None, dt, weights, comfort)
        p_t3, p_t2, p_t1, p_t = history
        jerk = [score.last_jerk(p_t[r], p_t1[r], p_t2[r], p_t3[r], dt) for r in range(2)]
        definition = score.step_errors(reference=reference if with_reference else None, master=master,
                                       slave_mapped=slave_mapped, intended=intended, force=force, jerk=jerk,
                                       handle_weights=weights, force_comfort=comfort)
        assert list(compiled) == list(definition)
        np.testing.assert_array_max_ulp(np.array(list(compiled.values())),
                                        np.array([float(v) for v in definition.values()]), maxulp=4)


def test_the_compiled_step_errors_refuse_a_wrong_shape_by_name():
    from bilateral_env import outputs

    signals = {"master": np.zeros(3), "slave_mapped": np.zeros(3), "intended": np.zeros((2, 3)),
               "force": np.zeros((2, 3))}
    with pytest.raises(ValueError, match=r"handle_history must have shape \(4, 2, 3\), got \(3, 2, 3\)"):
        outputs.step_errors(signals, np.zeros((3, 2, 3)), None, 0.1, (0.5, 0.5), None)
    with pytest.raises(ValueError, match=r"master must have shape \(3,\), got \(2,\)"):
        outputs.step_errors({**signals, "master": np.zeros(2)}, np.zeros((4, 2, 3)), None, 0.1, (0.5, 0.5), None)


def test_the_handle_history_keeps_the_last_four_oldest_first_and_pads_the_first_step():
    """handle_history_after's in-place shift against the list it replaced: [first] * 3 + [first], then
    each step drops the oldest."""
    from bilateral_env import outputs

    rng = np.random.default_rng(3)
    history, expected = None, []
    for step in range(1, 7):
        signals = {"master": rng.normal(size=3), "slave_mapped": rng.normal(size=3)}
        handles = np.stack([signals["master"], signals["slave_mapped"]])
        expected = ([handles] * 3 if step == 1 else expected[1:]) + [handles]
        history = outputs.handle_history_after(history, signals, step)
        np.testing.assert_array_equal(history, np.stack(expected))
