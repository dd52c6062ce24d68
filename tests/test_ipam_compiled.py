"""The iPAM loop's compiled period (issue 23) against the readouts and the iteration it replaces."""

import pickle

import gymnasium as gym
import numpy as np
import pytest

import bilateral_env
from bilateral_env.ipam import arm_model as am
from bilateral_env.ipam import loop
from bilateral_env.ipam.rawdata import raw_data
from bilateral_env.robots import serial_chain_pose


def _moving_env():
    env = gym.make("IpamHandToMouth-v1")
    env.reset(seed=0)
    for _ in range(15):   # mid-movement: the cuffs loaded, the arm moving
        env.step(np.zeros(12, np.float32))
    return env.unwrapped


def test_constraint_rows_through_mjdata_pointers_are_the_bindings_rows():
    u = _moving_env()
    m, d = u.physics.model, u.physics.data
    efc_type, efc_id, efc_force = loop._constraint_rows(raw_data(m, d), loop.CUFF_ROWS)
    np.testing.assert_array_equal(efc_force, d.efc_force[:loop.CUFF_ROWS])
    np.testing.assert_array_equal(efc_id, d.efc_id[:loop.CUFF_ROWS])
    out = np.empty(6)
    loop._orthosis_forces(efc_type, efc_id, efc_force, u.physics.cuffs, out)
    np.testing.assert_array_equal(out, u.physics.orthosis_forces())
    assert np.linalg.norm(out[:3]) > 5.0   # the arm's weight on the upper cuff: real rows, not zeros


def test_newton_estimate_is_eq_4_fixed_point():
    """newton_ik reaches the q that eq. 4's J^T iteration converges to, in a few steps."""
    u = _moving_env()
    arm, target = u.physics.arm, u.physics.robot_orthosis_positions()
    seed = u.state.q_est + np.r_[0.002, -0.002, np.deg2rad([1.0, -1.0, 1.0, 1.0])]
    J = np.empty((6, 6))
    q_newton, residual, steps = am.newton_ik(target, seed, arm, 1e-10, 20, J)
    q_jt, residual_jt, _ = am.jt_ik(target, seed, arm, 0.5, 1e-10, 400000)
    assert residual < 1e-10 and residual_jt < 1e-10 and steps <= 4
    np.testing.assert_allclose(q_newton, q_jt, atol=1e-7)
    J_ref, p = np.empty((6, 6)), np.empty(6)
    am.orthosis_jacobian(q_newton, arm, J_ref, p)
    np.testing.assert_array_equal(J, J_ref)   # the Jacobian left for eq. 6 is at the returned q


def test_one_compiled_call_per_tick_or_per_period_give_the_same_log():
    """Ticks run one compiled call each (the therapist's path) and all in one call give the same log."""
    logs = []
    for external in (None, lambda physics, tick: np.zeros(6)):
        u = _moving_env()
        c, k = u.cfg.assistance.gains(np.zeros(6), np.zeros(6))
        t = (u.state.tick + np.arange(1, 51)) * u.physics.dt
        logs.append(loop.run_ticks(u.physics, u.state, u.params, u.movement.at(t), c, k, external=external))
    for a, b in zip(*logs):
        np.testing.assert_array_equal(a, b)


def test_the_compiled_period_takes_any_float_layout_and_refuses_a_wrong_size():
    """The period's compiled entry is called without numba's type checks (loop.period_entry), so
    run_ticks hands it float64 C arrays whatever it is given: float32, strided, read-only or integer
    gains give the log of their plain float64 copy; a gain of the wrong size, which the entry would read
    out of bounds, is refused."""
    def log_with(gains):
        u = _moving_env()
        c, k = u.cfg.assistance.gains(np.zeros(6), np.zeros(6))
        t = (u.state.tick + np.arange(1, 21)) * u.physics.dt
        return loop.run_ticks(u.physics, u.state, u.params, u.movement.at(t), gains(c), gains(k))

    def read_only(a):
        a = np.array(a)
        a.flags.writeable = False
        return a

    odd = (lambda a: a.astype(np.float32), lambda a: np.repeat(a, 2)[::2], read_only,
           lambda a: np.round(a).astype(np.int64))
    for layout in odd:
        plain = log_with(lambda a, layout=layout: np.array(layout(a), dtype=np.float64))
        for a, b in zip(log_with(layout), plain):
            np.testing.assert_array_equal(a, b)
    for wrong in (lambda a: 5.0, lambda a: a[:5], lambda a: a.reshape(2, 3)):
        with pytest.raises(ValueError, match="expected an array of shape"):
            log_with(wrong)


@pytest.mark.parametrize("env_id", sorted(bilateral_env.IPAM_IDS))
def test_robot_targets_put_the_orthoses_at_the_demand(env_id):
    """Every tick's UR5 targets are the closed-form IK of FK(q_demand) (004 eq. 2): within 1e-9 m of the
    orthosis positions and 1e-9 rad of the tool's rotation, under random actions on each arm (the one
    Newton step it falls back on near a singularity leaves up to 3e-8 m on P50M's nominal run)."""
    env = gym.make(env_id)
    u = env.unwrapped
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    worst_p = worst_R = 0.0
    for _ in range(u.n_nominal):
        _, _, terminated, truncated, _ = env.step(rng.uniform(-1.0, 1.0, 12).astype(np.float32))
        log = u.last_log
        for q_demand, cmd in zip(log.q_demand, log.robot_cmd):
            target = np.empty(6)
            am.orthosis_positions(q_demand, u.physics.arm, target)
            for r, chain in enumerate((u.physics.robot_ik.upper, u.physics.robot_ik.lower)):
                R, p = np.empty((3, 3)), np.empty(3)
                serial_chain_pose(cmd[6 * r:6 * r + 6], chain, R, p, np.empty((6, 3)), np.empty((6, 3)))
                worst_p = max(worst_p, np.abs(p - target[3 * r:3 * r + 3]).max())
                worst_R = max(worst_R, np.abs(R - u.physics.tool_R).max())
        if terminated or truncated:
            break
    assert truncated and not terminated
    assert worst_p < 1e-9 and worst_R < 1e-9


def test_pickled_env_reads_its_own_mjdata():
    """The compiled loop's views of MjData (physics.raw, built once) are rebuilt for an unpickled env, never
    carried as a copy of the original's: the clone's views point into its own MjData and it continues as
    the original does."""
    u = _moving_env()
    clone = pickle.loads(pickle.dumps(u))
    for env in (u, clone):
        raw, data = env.physics.raw, env.physics.data
        assert raw.arena_f64.ctypes.data == raw.arena_address
        assert int(raw.pointers[raw.efc_force]) == data.efc_force.ctypes.data
    assert clone.physics.raw.arena_address != u.physics.raw.arena_address
    action = np.full(12, 0.3, np.float32)
    for _ in range(3):
        o1, r1, *_ = u.step(action)
        o2, r2, *_ = clone.step(action)
        assert np.array_equal(o1, o2) and r1 == r2
