"""The spastic patient (v2 ids; bilateral_env/spasticity.py): each element against a known answer, the
compiled tick against the NumPy geometry, the schedule's dependence on the patient, and stability at
the edges of what its config accepts."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import bilateral_env  # noqa: F401  (registers the ids)
from bilateral_env.config import ConfigError
from bilateral_env.layout import action_from_gains
from bilateral_env.patient import PatientConfig
from bilateral_env.spasticity import (
    SHOULDER,
    disabled,
    empty_state,
    force_velocity,
    reflex_torque,
    shoulder_stretch,
    stretch_angle,
    stretch_axis,
    unit,
)

CFG = PatientConfig.load()


def params(**fields):
    """SpasticParams of an affected arm (row 1) with the shipped model's mechanics and ``fields``."""
    m = CFG.spastic
    base, _ = disabled()
    return base._replace(**{"enabled": True, "h": 0.02, "mu": m.reflex_velocity_gain, "v_max": m.max_shortening_speed,
                            "hill_k": m.hill_curvature, "ecc_max": m.eccentric_max, "ecc_speed": m.eccentric_speed,
                            **fields})


def reflex_params(threshold=0.5, gain=10.0, max_torque=20.0):
    th, g, mx = np.zeros((2, 2)), np.zeros((2, 2)), np.zeros((2, 2))
    th[1] = threshold
    g[1] = gain
    mx[1] = max_torque
    return params(threshold=th, gain=g, max_torque=mx)


# ----------------------------------------------------------------------------- muscle mechanics
def test_force_velocity_is_hill_shortening_and_an_eccentric_plateau_lengthening():
    p = params()
    assert force_velocity(0.0, p) == 1.0
    # Hill (1938): (1 - u/v_max) / (1 + u/(k v_max)); at u = v_max/2, k = 0.25: 0.5 / 3.
    assert force_velocity(-p.v_max / 2, p) == pytest.approx(0.5 / (1 + 0.5 / p.hill_k))
    assert force_velocity(-p.v_max, p) == 0.0
    assert force_velocity(p.ecc_speed, p) == pytest.approx(1 + (p.ecc_max - 1) / 2)   # half the plateau
    v = np.linspace(-p.v_max, 20.0, 200)
    f = np.array([force_velocity(x, p) for x in v])
    assert np.all(np.diff(f) > 0) and f[-1] < p.ecc_max   # monotone, bounded by the plateau


# ----------------------------------------------------------------------------- geometry
def test_stretch_angle_of_a_rotation_about_the_axis_is_its_angle():
    start = unit(np.array([0.5, -0.1, -0.8]))
    axis = stretch_axis(start, "sagittal", -1.0)
    assert axis @ start == pytest.approx(0.0, abs=1e-12)
    angles = np.deg2rad([-30.0, 0.0, 15.0, 100.0])
    # Rodrigues: the start rotated by each angle about the axis.
    rotated = np.array([start * math.cos(a) + np.cross(axis, start) * math.sin(a) for a in angles])
    np.testing.assert_allclose(stretch_angle(rotated, start, axis), angles, atol=1e-12)
    p = params(stretch_axis=np.stack([axis, axis]), start_dir=np.stack([start, start]))
    shoulder = np.array([0.1, 0.2, 0.3])
    compiled = [shoulder_stretch(shoulder, shoulder + 0.27 * d, p, 1) for d in rotated]
    np.testing.assert_allclose(compiled, angles, atol=1e-12)
    # Raising the hand is the + direction for the sagittal and frontal exercises.
    assert (np.cross(axis, start))[2] > 0


# ----------------------------------------------------------------------------- the stretch reflex
def catch_angle(v: float, p) -> float:
    """The stretch at which a constant-velocity stretch first recruits the reflex (seen now)."""
    x = np.linspace(0.0, 1.0, 100001)
    torques = np.array([reflex_torque(xi, v, v, SHOULDER, p, 1, 1.0) for xi in x[::100]])
    first = np.flatnonzero(torques > 0)[0]
    return x[::100][first]


def test_the_catch_comes_at_lambda_minus_mu_v_earlier_and_harder_the_faster_the_stretch():
    p = reflex_params(threshold=0.6)
    for v in (0.2, 1.0, 2.0):   # 11-115 deg/s, the Tardieu V1..V3 span
        assert catch_angle(v, p) == pytest.approx(0.6 - p.mu * v, abs=2e-3)
    x = 0.65
    slow, fast = reflex_torque(x, 0.2, 0.2, SHOULDER, p, 1, 1.0), reflex_torque(x, 2.0, 2.0, SHOULDER, p, 1, 1.0)
    assert fast > slow > 0.0   # velocity-dependent resistance (Lance 1980)
    # The known answer: G (x + mu v - lambda) f_V(v).
    assert fast == pytest.approx(p.gain[1, 0] * (x + p.mu * 2.0 - 0.6) * force_velocity(2.0, p))


def test_a_catch_below_lambda_releases_when_the_stretch_pauses_and_one_beyond_it_holds():
    p = reflex_params(threshold=0.6)
    below = 0.6 - 0.5 * p.mu * 1.5   # caught at 1.5 rad/s, short of lambda
    assert reflex_torque(below, 1.5, 1.5, SHOULDER, p, 1, 1.0) > 0.0
    assert reflex_torque(below, 0.0, 0.0, SHOULDER, p, 1, 1.0) == 0.0   # Tardieu grade 2: release
    assert reflex_torque(0.7, 0.0, 0.0, SHOULDER, p, 1, 1.0) == pytest.approx(p.gain[1, 0] * 0.1)   # held
    assert reflex_torque(0.7, 0.0, 0.0, SHOULDER, p, 0, 1.0) == 0.0   # the unaffected arm has none
    assert reflex_torque(5.0, 0.0, 0.0, SHOULDER, p, 1, 1.0) == p.max_torque[1, 0]   # the group's strength


# ----------------------------------------------------------------------------- in the env
def passive_episode(stage=5, action=1.0, steps=None, patient=None, seed=0, env_id="BilateralPassive-v2"):
    env = gym.make(env_id, stage=stage, subject="S8", patient=patient or {})
    env.reset(seed=seed)
    u = np.full((2, 3), action)
    a = action_from_gains(u, u).astype(np.float32)
    infos = []
    for _ in range(steps or env.unwrapped.n_nominal):
        _, _, terminated, truncated, info = env.step(a)
        infos.append(info)
        if terminated or truncated:
            break
    return env.unwrapped, infos


@pytest.fixture(scope="module")
def stiff_stage5():
    return passive_episode(stage=5, action=1.0, steps=140)


def test_the_reflex_fires_inside_the_arc_on_the_affected_arm_only(stiff_stage5):
    env, infos = stiff_stage5
    p = env.patient.params.spastic
    reflex = np.array([i["reflex"] for i in infos])
    stretch = np.array([i["stretch"] for i in infos])
    assert np.all(reflex[:, 0] == 0.0) and reflex[:, 1].max() > 1.0
    first = np.flatnonzero(reflex[:, 1] > 0)[0]
    # Recruited where the affected shoulder's stretch passes lambda - mu v (v <= the arc's 10 deg/s),
    # inside the exercise's 120 deg arc.
    lam = p.threshold[1, SHOULDER]
    assert lam - p.mu * np.deg2rad(12) - 0.02 < stretch[first, 1] < lam + 0.05 < np.deg2rad(120)


def test_end_range_torque_rises_exponentially_with_the_configured_stiffness_at_the_limit(stiff_stage5):
    env, infos = stiff_stage5
    p = env.patient.params.spastic
    k = CFG.spastic.end_range_stiffness
    # T = k w exp((x - limit) / w): dT/dx at the limit is k; e-fold per width.
    stretch = np.array([i["stretch"][1] for i in infos])
    torque = np.array([i["end_range"][1] for i in infos])
    tone = np.array([i["tone"][1] for i in infos])
    expected = tone * k * p.end_width * np.exp((stretch - p.end_limit[1]) / p.end_width)
    # info's stretch, tone and torque are all the period's last tick's: equal to rounding.
    np.testing.assert_allclose(torque, expected, rtol=1e-9)
    assert p.end_width == pytest.approx(np.deg2rad(CFG.spastic.end_range_width_deg))


def test_tone_declines_with_cumulative_stretch(stiff_stage5):
    env, infos = stiff_stage5
    tone = np.array([i["tone"][1] for i in infos])
    assert tone[0] > tone[-1] >= 1 - CFG.spastic.tone_decline
    assert np.all(np.diff(tone) <= 1e-15)   # never recovers within the exercise


def test_a_robot_past_the_contracture_is_stopped_by_the_range_guard_and_a_nominal_one_is_not():
    _, stiff = passive_episode(stage=5, action=1.0, steps=200)
    assert stiff[-1]["safety_stop"] is not None
    _, nominal = passive_episode(stage=5, action=0.0, steps=200)
    assert all(i["safety_stop"] is None for i in nominal)


def test_the_spasm_is_a_muscle_yielding_lowers_its_force():
    """One spasm, the stretch held still against it (stiff) or let shorten (limp): the flexor's
    force-length-velocity makes the yielding robot meet less of it (compiled tick, synthetic readouts)."""
    m = CFG.spastic
    p = params(length_gain=m.spasm_length_gain, elbow_rest=np.array([2.4, 2.4]))
    from bilateral_env.patient import ArmReadouts
    from bilateral_env.spasticity import spastic_torques

    def elbow_torque(q_elbow, qd_elbow):
        sensed = ArmReadouts.empty()
        for a in sensed:
            a[:] = 0.0
        sensed.q[:, 4], sensed.qd[:, 3] = q_elbow, qd_elbow
        sensed.joints[:, 0], sensed.hands[:] = 0.0, [0.3, 0.0, 0.0]
        tau = np.zeros((2, 7))
        dofs = np.zeros((2, 7))
        dofs[1, 3] = 6.0
        spastic_torques(0, sensed, np.array([0.0, 1.0]), dofs, np.full(2, np.nan), np.zeros((2, 7)), p,
                        empty_state(1), tau)
        return tau[1, 3]

    held = elbow_torque(2.4, 0.0)
    assert held == pytest.approx(6.0)
    assert elbow_torque(2.4, -0.5) > held          # stretched while contracting: eccentric, harder
    assert elbow_torque(2.4, 0.5) < held           # shortening: Hill
    assert elbow_torque(2.6, 0.0) == pytest.approx(6.0 * (1 - m.spasm_length_gain * 0.2))   # shorter, weaker


def test_slacking_decays_the_drive_when_the_error_is_small_and_restores_it_on_error():
    from bilateral_env.patient import ArmReadouts
    from bilateral_env.spasticity import spastic_torques

    m = CFG.spastic
    h = 0.02
    p = params(slack_floor=np.array([1.0, 0.3]), slack_rate=1 - math.exp(-h / m.slack_time),
               recover_rate=1 - math.exp(-h / m.recover_time), slack_error=0.01)
    sensed = ArmReadouts.empty()
    for a in sensed:
        a[:] = 0.0
    sensed.hands[:] = [0.3, 0.0, 0.0]
    state = empty_state(int(3 * m.slack_time / h) + 2)
    gravcomp = np.zeros((2, 7))
    gravcomp[:, 1] = 2.0

    def run(ticks, error):
        tau = np.zeros((2, 7))
        for k in range(ticks):
            tau[:] = 0.0
            spastic_torques(k, sensed, np.zeros(2), np.zeros((2, 7)), np.array([np.nan, error]), gravcomp, p,
                            state, tau)
        return tau

    tau = run(int(round(m.slack_time / h)), 0.0)
    # After one slack_time with no error: 1 - (1 - floor)(1 - 1/e) of the drive left.
    assert state.drive[1] == pytest.approx(1 - 0.7 * (1 - math.exp(-1)), rel=1e-9)
    assert state.drive[0] == 1.0   # no error signal: the unaffected arm does not slack
    # The weight it no longer carries loads the arm: -(1 - drive) x its muscles' share.
    assert tau[1, 1] == pytest.approx(-(1 - state.drive[1]) * 2.0)
    before = state.drive[1]
    run(int(round(m.recover_time / h)), 0.05)   # an error above slack_error: back toward full drive fast
    assert state.drive[1] == pytest.approx(1 - (1 - before) * math.exp(-1), rel=1e-9)


# ----------------------------------------------------------------------------- schedules and versions
def schedule(env_id, subject, stage, seed):
    env = gym.make(env_id, subject=subject, stage=stage)
    env.reset(seed=seed)
    u = env.unwrapped
    return u.intention.phase.copy(), u.behaviour.spasm.copy()


@pytest.mark.parametrize("env_id", ["BilateralActive-v2", "BilateralSelfMimic-v2"])
def test_one_seed_gives_different_patients_different_schedules_in_v2(env_id):
    a, b, c = schedule(env_id, "S1", 5, 3), schedule(env_id, "S2", 5, 3), schedule(env_id, "S1", 6, 3)
    assert not np.array_equal(a[0], b[0]) and not np.array_equal(a[0], c[0])
    again = schedule(env_id, "S1", 5, 3)
    assert np.array_equal(a[0], again[0]) and np.array_equal(a[1], again[1])   # still a function of both


def test_v1_keeps_its_seed_only_schedule():
    a, b = schedule("BilateralActive-v1", "S1", 5, 3), schedule("BilateralActive-v1", "S2", 5, 3)
    assert np.array_equal(a[0], b[0])


def test_v2_uses_the_reviewed_score_and_reports_the_time_above_comfort():
    env, infos = passive_episode(stage=6, action=1.0, steps=120)
    assert env.score_cfg.force_comfort_n == 25.0 and env.score_cfg.scales.master_slave_mm == 10.0
    for info in infos:
        force = np.linalg.norm(info["force"], axis=1)
        assert info["metric_force_above_frac"] == pytest.approx(np.mean(force > 25.0))
        expected = -0.3 * (info["metric_force_n"] + 25.0 * info["metric_force_above_frac"]) / 25.0 / env.n_nominal
        assert info["reward_force"] == pytest.approx(expected, rel=1e-12)


def test_a_misspelt_spastic_key_is_refused_by_name():
    with pytest.raises(ConfigError, match="reflex_velocity_gian"):
        gym.make("BilateralPassive-v2", patient={"spastic": {"reflex_velocity_gian": 0.1}})
    with pytest.raises(ConfigError, match="rom_guard_deg"):
        gym.make("BilateralPassive-v2", patient={"spastic": {"rom_guard_deg": -1.0}})


# ----------------------------------------------------------------------------- stability at the edges
STRONGEST_STAGE = {"reflex_stiffness": [20.0, 20.0], "reflex_max_torque": [20.0, 20.0], "catch_fraction": 0.05,
                   "elbow_threshold_deg": 0.0, "clonus_torque": 5.0, "end_range_fraction": 0.7,
                   "slack_floor": 0.0}
EDGES = {
    "strongest": {"spastic": {"reflex_velocity_gain": 0.2, "eccentric_max": 2.0, "spasm_length_gain": 3.0,
                              "end_range_stiffness": 100.0, "end_range_width_deg": 2.0, "relax_time": 5.0,
                              "slack_time": 0.1, "recover_time": 0.01, "stages": {"5": STRONGEST_STAGE},
                              "subject_variation": {"catch_factor": [0.5, 0.5], "reflex_factor": [1.5, 1.5],
                                                    "end_range_factor": [0.8, 0.8]},
                              "side_time_factor": [1.0, 1.0]}},
    "weakest": {"spastic": {"reflex_velocity_gain": 0.0, "eccentric_max": 1.0, "max_shortening_speed": 0.5,
                            "end_range_stiffness": 0.0, "relax_time": 0.001, "slack_time": 60.0}},
}


@pytest.mark.parametrize("edge", sorted(EDGES))
@pytest.mark.parametrize("env_id", ["BilateralPassive-v2", "BilateralActiveAbduction-v2", "BilateralSelfMimic-v2",
                                    "BilateralSelfCooperative-v2"])
def test_no_stop_and_no_sustained_oscillation_under_the_nominal_scheduler_at_the_config_edges(env_id, edge):
    env, infos = passive_episode(stage=5, action=0.0, steps=150, patient=EDGES[edge], env_id=env_id)
    assert all(i["safety_stop"] is None for i in infos), infos[-1]["safety_stop"]
    # No self-sustained oscillation: the affected hand's speed over the last 5 s stays that of the
    # exercise (<= the watchdog's 0.25 m/s, and no 3-10 Hz ringing: the step-to-step speed change small).
    speed = np.array([np.linalg.norm(i["velocity"][1]) for i in infos[-50:]])
    assert speed.max() < 0.25 and np.abs(np.diff(speed)).max() < 0.1


def test_reflex_and_end_range_torques_oppose_the_stretch_on_the_upper_arm():
    """Synthetic readouts: the upper arm's rotational Jacobian is the identity on the ball's dofs, so a
    rotation rate w of the ball turns the shoulder-to-hand direction about w; the stretch grows with
    rotation about the stretch axis n. The generalised torque's power against that rotation, tau . n,
    must be negative (resisting) for the reflex and the end range, and the elbow's must resist extension."""
    from bilateral_env.patient import ArmReadouts
    from bilateral_env.spasticity import spastic_torques

    start = unit(np.array([1.0, 0.0, -0.5]))
    axis = stretch_axis(start, "sagittal", 1.0)
    angle = 1.0   # rad past the start: beyond lambda (0.5) and the end range's limit (0.8)
    hand_dir = start * math.cos(angle) + np.cross(axis, start) * math.sin(angle)
    th, g, mx = np.zeros((2, 2)), np.zeros((2, 2)), np.zeros((2, 2))
    th[1] = [0.5, 0.1]
    g[1], mx[1] = 10.0, 20.0
    p = params(threshold=th, gain=g, max_torque=mx, stretch_axis=np.stack([axis, axis]),
               start_dir=np.stack([start, start]), elbow_rest=np.array([2.4, 2.4]),
               end_limit=np.array([0.8, 0.8]), end_stiffness=np.array([0.0, 30.0]), end_width=0.05,
               tone_decline=np.zeros(2), tone_stretch=1.0)
    sensed = ArmReadouts.empty()
    for a in sensed:
        a[:] = 0.0
    sensed.hands[:] = 0.27 * hand_dir
    sensed.jac_upper[:, :, :3] = np.eye(3)
    sensed.q[:, 4] = 2.4 - 0.3   # the elbow extended 0.3 rad past its start: beyond its lambda (0.1)
    state = empty_state(3)
    for k in range(3):   # the reflex reads the stretch reflex_delay late: fill the history first
        tau = np.zeros((2, 7))
        spastic_torques(k, sensed, np.zeros(2), np.zeros((2, 7)), np.full(2, np.nan), np.zeros((2, 7)), p, state, tau)
    assert state.reflex[1] > 0 and state.end_range[1] > 0
    assert tau[1, :3] @ axis == pytest.approx(-(state.reflex[1] - (tau[1, 3])) - state.end_range[1])
    assert tau[1, :3] @ axis < 0          # the shoulder is pushed back toward less stretch
    assert tau[1, 3] > 0                  # elbow flexion resists the extension
    assert np.all(tau[0] == 0.0)          # the unaffected arm feels none of it


def test_a_stretch_held_beyond_lambda_beats_in_a_clonus_at_its_frequency_that_decays_with_its_time():
    """Modified Tardieu grade 3 on synthetic readouts: the shoulder held 0.2 rad past lambda (no tonic
    reflex: gain 0) gives clonus_torque exp(-t/decay) sin(2 pi f t), t the time held; a stretch let back
    below lambda ends it at once."""
    from bilateral_env.patient import ArmReadouts
    from bilateral_env.spasticity import spastic_torques

    m = CFG.spastic
    h, torque = 0.002, 1.5   # 500 Hz: 6 Hz resolved to 1 %
    start = unit(np.array([1.0, 0.0, -0.5]))
    axis = stretch_axis(start, "sagittal", 1.0)
    th = np.zeros((2, 2))
    th[1] = [0.5, 10.0]
    p = params(h=h, threshold=th, stretch_axis=np.stack([axis, axis]), start_dir=np.stack([start, start]),
               clonus_torque=np.array([0.0, torque]), clonus_omega=2 * np.pi * m.clonus_frequency,
               clonus_decay=m.clonus_decay, hold_speed=m.hold_speed, tone_decline=np.zeros(2), tone_stretch=1.0)
    sensed = ArmReadouts.empty()
    for a in sensed:
        a[:] = 0.0

    def hold_at(angle, ticks, state, k0=0):
        sensed.hands[:] = 0.27 * (start * math.cos(angle) + np.cross(axis, start) * math.sin(angle))
        out = []
        for k in range(k0, k0 + ticks):
            spastic_torques(k, sensed, np.zeros(2), np.zeros((2, 7)), np.full(2, np.nan), np.zeros((2, 7)), p,
                            state, np.zeros((2, 7)))
            out.append(state.reflex[1])
        return np.array(out)

    n = int(round(4 * m.clonus_decay / h))
    state = empty_state(n + 200)
    beats = hold_at(0.7, n, state)
    t = h * np.arange(1, n + 1)   # the time held after each tick
    np.testing.assert_allclose(beats, torque * np.exp(-t / m.clonus_decay) * np.sin(2 * np.pi * m.clonus_frequency * t),
                               atol=1e-9)
    spectrum = np.abs(np.fft.rfft(beats * np.exp(t / m.clonus_decay)))   # the carrier, the decay undone
    assert np.fft.rfftfreq(n, h)[np.argmax(spectrum)] == pytest.approx(m.clonus_frequency, rel=0.01)
    assert np.abs(beats[-int(0.5 / h):]).max() < torque * math.exp(-3.5)   # fatigable: < 10 s
    assert np.all(hold_at(0.3, 50, state, n) == 0.0)   # below lambda: gone


def test_a_reversed_range_and_spastic_overrides_on_a_non_spastic_patient_are_refused_by_name():
    with pytest.raises(ConfigError, match=r"catch_factor: \[1.2, 0.8\] is reversed"):
        gym.make("BilateralPassive-v2", patient={"spastic": {"subject_variation": {
            "catch_factor": [1.2, 0.8], "reflex_factor": [0.7, 1.3]}}})
    with pytest.raises(ConfigError, match="side_time_factor"):
        gym.make("BilateralSelfMimic-v1", patient={"self_program": {"side_time_factor": [2.0, 1.3]}})
    for env_id in ("BilateralPassive-v1", "BilateralPassive-v0"):
        with pytest.raises(ConfigError, match="patient.spastic: .* v2 ids"):
            gym.make(env_id, patient={"spastic": {"relax_time": 1.0}})
