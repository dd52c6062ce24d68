"""The adaptive patient of the v1 ids (issue 11): movement programs, spasms, fatigue, ground truth in info."""

import gymnasium as gym
import numpy as np
import pytest

from bilateral_env import FAMILIES, layout
from bilateral_env.intention import (
    HOLD,
    MOVE,
    REST,
    active_program,
    fatigue_capacity,
    minimum_jerk_moves,
    self_program,
    spasm_levels,
)
from bilateral_env.patient import PatientConfig, spasm_dofs
from bilateral_env.trajectories import ExercisesConfig, minimum_jerk, square_corners

CFG = PatientConfig.load()
T = np.arange(0.0, 120.0, 0.02)   # the neural rate's samples


def test_minimum_jerk_moves_reach_their_targets_and_superpose_a_change_of_target():
    """Flash & Hogan: x(t) = x0 + d s(tau); a target change is a second move superposed (Flash & Henis)."""
    t = np.linspace(0, 4, 401)
    d1, d2 = np.array([0.08, 0, 0]), np.array([-0.02, 0.05, 0])
    single, moving = minimum_jerk_moves(t, [(0.5, 1.5, d1)])
    np.testing.assert_allclose(single[t >= 2.0], np.tile(d1, ((t >= 2.0).sum(), 1)), atol=1e-15)
    np.testing.assert_allclose(single[:, 0], d1[0] * minimum_jerk(np.clip((t - 0.5) / 1.5, 0, 1)), atol=1e-15)
    assert moving[(t > 0.5) & (t < 2.0)].all() and not moving[(t < 0.5) | (t >= 2.0)].any()
    double, _ = minimum_jerk_moves(t, [(0.5, 1.5, d1), (1.0, 1.2, d2)])
    np.testing.assert_allclose(double[-1], d1 + d2, atol=1e-15)   # ends at the new target
    v = np.gradient(double, t, axis=0)
    assert np.abs(v[0]).max() == 0.0 and np.abs(v[-1]).max() < 1e-12   # starts and ends at rest


def test_active_program_rests_moves_holds_and_returns_to_the_reference():
    rng = np.random.default_rng(0)
    move = active_program(T, CFG.active_program, 0.08, 0.2, rng)
    assert set(np.unique(move.phase)) == {REST, MOVE, HOLD}
    at_rest = move.phase == REST
    np.testing.assert_allclose(move.offset[at_rest], 0.0, atol=1e-12)   # resting means on the reference
    np.testing.assert_array_equal(move.effort, (~at_rest).astype(float))  # and no voluntary drive
    hold = move.phase == HOLD
    assert np.linalg.norm(move.offset[hold], axis=1).min() > 0.04 * 0.5 * 0.99  # held away from it
    assert np.linalg.norm(move.offset, axis=1).max() <= 0.08 * (1 + 1e-9) * 2   # a retarget can add a second reach
    speed = np.linalg.norm(np.gradient(move.offset, T, axis=0), axis=1)
    assert speed.max() < 0.25   # the intention itself stays below the watchdog's handle speed (0.25 m/s)
    np.testing.assert_array_equal(move.offset[:, 0], 0.0)   # nothing along the path (the frame's first axis)
    again = active_program(T, CFG.active_program, 0.08, 0.2, np.random.default_rng(0))
    np.testing.assert_array_equal(again.offset, move.offset)   # seeded


def test_self_program_visits_the_corners_at_its_own_pace():
    sq = ExercisesConfig.load().square
    move = self_program(T, sq, CFG.self_program, -1.0, np.random.default_rng(3))
    corners = square_corners(sq, -1.0)
    held = move.offset[move.phase == HOLD]
    # every hold is at a corner or part-way along a side (a hesitation), never off the square's sides
    dist_to_sides = np.min([np.linalg.norm(np.cross(held - corners[k], corners[k + 1] - corners[k]), axis=1)
                            / np.linalg.norm(corners[k + 1] - corners[k]) for k in range(4)], axis=0)
    assert dist_to_sides.max() < 1e-9
    np.testing.assert_array_equal(move.effort, 1.0)
    assert {MOVE, HOLD} == set(np.unique(move.phase))


def test_spasm_levels_follow_their_rate_and_stay_in_unit_range():
    rng = np.random.default_rng(1)
    t = np.arange(0.0, 3600.0, 0.02)
    level = spasm_levels(t, 4.0, (1.0, 3.0), rng)
    assert level.min() >= 0.0 and level.max() <= 1.0
    onsets = np.flatnonzero((level[1:] > 0) & (level[:-1] == 0))
    assert 200 < len(onsets) < 280   # Poisson, 240 expected in an hour (overlaps merge a few)
    assert spasm_levels(t, 0.0, (1.0, 3.0), rng).max() == 0.0


def test_fatigue_loses_its_fraction_by_the_end():
    capacity = fatigue_capacity(np.array([0.0, 50.0, 100.0, 150.0]), 0.4, 100.0)
    np.testing.assert_allclose(capacity, [1.0, 0.8, 0.6, 0.6])


def test_spasm_torque_is_the_flexor_synergy_in_dof_coordinates():
    """Elbow flexion (+), shoulder abduction (the ball's local x times the side sign), wrist flexion."""
    for side in (-1.0, 1.0):
        tau = spasm_dofs(CFG.spasm.pattern, 6.0, side)
        assert tau[3] == pytest.approx(6.0)                  # the elbow hinge
        assert tau[0] == pytest.approx(side * 0.5 * 6.0)     # abduction on the ball's local x
        assert tau[5] == pytest.approx(0.3 * 6.0) and tau[1] == 0.0


@pytest.mark.parametrize("env_id", [FAMILIES["active"][0], FAMILIES["self"][0], FAMILIES["passive"][0]])
def test_ground_truth_is_in_info_and_drives_the_patient(env_id):
    env = gym.make(env_id, stage=5, subject="S3")
    _, info = env.reset(seed=2)
    u = env.unwrapped
    assert u.options.behaviour == "adaptive"
    infos = [env.step(np.zeros(layout.ACTION_SIZE, np.float32))[-1] for _ in range(300)]
    phases = np.array([i["phase"] for i in infos])
    effort = np.array([i["effort"] for i in infos])
    if u.protocol.family == "passive":
        np.testing.assert_array_equal(effort, 0.0)      # the passive patient intends nothing
    else:
        np.testing.assert_array_equal(phases[:, 0], phases[:, 1])   # both hands make the same movement
    capacity = np.array([i["capacity"] for i in infos])
    # the affected arm tires, and faster than the unaffected one
    assert np.all(np.diff(capacity[:, 1]) <= 0) and capacity[-1, 1] < capacity[-1, 0] <= 1.0
    spasm = np.array([i["spasm"] for i in infos])
    np.testing.assert_array_equal(spasm[:, 0], 0.0)     # the unaffected arm has none
    np.testing.assert_array_equal(u.patient.params.spasm[:, 1], u.behaviour.spasm[:, 1])


def test_the_paper_patient_has_none_of_the_behaviours():
    env = gym.make("BilateralActive-v0", stage=5)
    env.reset(seed=0)
    p = env.unwrapped.patient.params
    np.testing.assert_array_equal(p.effort, 1.0)
    np.testing.assert_array_equal(p.capacity, 1.0)
    np.testing.assert_array_equal(p.spasm, 0.0)


def test_an_unknown_behaviour_is_refused():
    with pytest.raises(ValueError, match="behaviour must be one of"):
        gym.make("BilateralActive-v0", behaviour="lazy")
