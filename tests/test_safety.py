"""The watchdog (issue 2 section 8): any episode can be stopped, whatever the policy does."""

import gymnasium as gym
import numpy as np
import pytest
from crosscheck_models import shoulder_angles

from bilateral_env import layout
from bilateral_env.arm import angles_to_posture
from bilateral_env.safety import Limits, describe_violation, instability, watchdog_scan

ZERO = np.zeros(layout.ACTION_SIZE, np.float32)
IDENTITY_POSTURE = np.array([1.0, 0, 0, 0, 0, 0, 0, 0])   # arm hanging, all 002 angles zero


SHOULDERS = np.array([[0, -0.2, 0], [0, 0.2, 0]], dtype=float)


def _limits():
    return Limits(force=140.0, speed=0.25, hand_distance_lo=np.full(2, 0.12), hand_distance_hi=np.full(2, 0.7),
                  robot_q_lo=np.full(12, -6.0), robot_q_hi=np.full(12, 6.0), robot_qd=np.full(12, 2.0),
                  affected_q_lo=np.full(7, -1.0), affected_q_hi=np.full(7, 1.0), shoulders=SHOULDERS,
                  affected_side=1.0, dt=0.002)


def _buffers(n=10):
    pos = np.repeat((SHOULDERS + [0.27, 0, 0])[None], n + 1, axis=0)
    return dict(force=np.zeros((n, 2, 3)), handle_pos=pos, robot_q=np.zeros((n, 12)), robot_qd=np.zeros((n, 12)),
                affected_posture=np.tile(IDENTITY_POSTURE, (n, 1)))


def first_violation(limits, **buffers):
    """The compiled scan's first violation as the env reports it."""
    return describe_violation(*watchdog_scan(buffers["force"], buffers["handle_pos"], buffers["robot_q"],
                                             buffers["robot_qd"], buffers["affected_posture"], limits))


def test_quiet_buffers_pass():
    assert first_violation(_limits(), **_buffers()) is None


@pytest.mark.parametrize("name, substep, mutate", [
    ("force", 6, lambda b: b["force"].__setitem__((6, 1, 2), 141.0)),
    # a 0.6 mm jump between two 2 ms substeps is 0.3 m/s > 0.25 m/s
    ("handle_speed", 6, lambda b: b["handle_pos"].__setitem__((slice(7, None), 0, 0), 0.27 + 0.0006)),
    # the slave's hand 0.05 m from its shoulder, from the start (no jump, so no speed trip)
    ("workspace", 0, lambda b: b["handle_pos"].__setitem__((slice(None), 1), [0.05, 0.2, 0.0])),
    ("robot_joint_limit", 6, lambda b: b["robot_q"].__setitem__((6, 3), 6.1)),
    ("robot_joint_speed", 6, lambda b: b["robot_qd"].__setitem__((6, 0), -2.5)),
    ("affected_arm_rom", 6, lambda b: b["affected_posture"].__setitem__((6, 4), 1.2)),       # the elbow
    ("affected_arm_rom", 4, lambda b: b["affected_posture"].__setitem__(4, angles_to_posture(  # 70 deg flexion
        np.array([1.2, 0, 0, 0, 0, 0, 0]), 1.0))),
])
def test_each_limit_trips_at_its_substep(name, substep, mutate):
    b = _buffers()
    mutate(b)
    reason = first_violation(_limits(), **b)
    assert reason is not None and reason.startswith(name) and reason.endswith(f"substep {substep}")


def _reference_first_violation(limits, *, force, handle_pos, robot_q, robot_qd, affected_posture):
    """The watchdog written with NumPy over the whole buffer: an independent implementation."""
    angles = np.concatenate([shoulder_angles(affected_posture[:, :4], limits.affected_side),
                             affected_posture[:, 4:]], 1)
    fnorm = np.linalg.norm(force, axis=-1).max(axis=1)
    speed = np.linalg.norm(np.diff(handle_pos, axis=0), axis=-1).max(axis=1) / limits.dt
    dist = np.linalg.norm(handle_pos[1:] - limits.shoulders[None], axis=-1)
    dlo, dhi, qlo, qhi = limits.hand_distance_lo, limits.hand_distance_hi, limits.robot_q_lo, limits.robot_q_hi
    alo, ahi = limits.affected_q_lo, limits.affected_q_hi
    hits = [fnorm > limits.force, speed > limits.speed, ((dist < dlo) | (dist > dhi)).any(axis=1),
            ((robot_q < qlo) | (robot_q > qhi)).any(axis=1), (np.abs(robot_qd) > limits.robot_qd).any(axis=1),
            ((angles < alo) | (angles > ahi)).any(axis=1)]
    values = [fnorm, speed, dist.max(axis=1)]   # what the reason reports for the first three checks
    first = [(int(np.flatnonzero(h)[0]), c) for c, h in enumerate(hits) if h.any()]
    if not first:
        return None
    substep, check = min(first)
    return substep, check, values[check][substep] if check < len(values) else None


def test_compiled_watchdog_agrees_with_a_numpy_scan_on_random_buffers():
    rng = np.random.default_rng(5)
    names = ("force", "handle_speed", "workspace", "robot_joint_limit", "robot_joint_speed", "affected_arm_rom")
    seen = set()
    for _ in range(300):
        b = _buffers(n=20)
        b["force"] = rng.normal(0, 50, (20, 2, 3))
        b["handle_pos"] = b["handle_pos"] + np.cumsum(rng.normal(0, 2e-4, (21, 2, 3)), axis=0)
        b["handle_pos"][:, :, 0] += rng.choice([0.0, 0.5]) * rng.uniform(0, 1)
        b["robot_q"] = rng.normal(0, 2.5, (20, 12))
        b["robot_qd"] = rng.normal(0, 0.8, (20, 12))
        b["affected_posture"] = np.stack([angles_to_posture(rng.normal(0, 0.45, 7), 1.0) for _ in range(20)])
        expected = _reference_first_violation(_limits(), **b)
        reason = first_violation(_limits(), **b)
        if expected is None:
            assert reason is None
        else:
            substep, check, value = expected
            detail = f" ({value:.3g})" if value is not None else ""
            assert reason == f"{names[check]}{detail} at substep {substep}", (reason, expected)
            seen.add(check)
    assert seen == set(range(6))   # every check was the first to trip somewhere


def test_force_just_below_the_limit_passes():
    b = _buffers()
    b["force"][3, 0] = [0.0, 0.0, 139.9]
    assert first_violation(_limits(), **b) is None


def test_instability_detection():
    q = np.zeros(5)
    assert instability(q, q, np.zeros(8, int), True) is None
    assert "non-finite" in instability(np.array([0.0, np.nan]), q, np.zeros(8, int), True)
    assert "warning" in instability(q, q, np.array([0, 0, 1, 0]), True)
    assert instability(q, q, np.array([0, 0, 1, 0]), False) is None


def test_watchdog_stops_an_episode_on_an_over_limit_push():
    env = gym.make("BilateralActive-v0")
    env.reset(seed=0)
    u = env.unwrapped
    u.data.xfrc_applied[u.model.body("master_handle").id, :3] = [0.0, 0.0, -400.0]
    terminated, info = False, {}
    for _ in range(10):
        _, _, terminated, truncated, info = env.step(ZERO)
        if terminated:
            break
    assert terminated and not truncated
    assert info["safety_stop"].startswith(("force", "handle_speed", "workspace"))
    steps_left = info["n_nominal"] - round(info["time"] / env.unwrapped.dt)
    cfg = env.unwrapped.score_cfg
    assert info["reward_stop"] == pytest.approx(-cfg.stop_cost * steps_left / info["n_nominal"])   # the gate


def test_watchdog_stops_a_simulator_blow_up():
    env = gym.make("BilateralActive-v0")
    env.reset(seed=0)
    u = env.unwrapped
    u.data.qvel[u.physics.idx.arm_dof["slave"][0]] = np.inf
    _, _, terminated, _, info = env.step(ZERO)
    assert terminated and info["safety_stop"].startswith("simulator_instability")


@pytest.mark.parametrize("action, message", [
    (np.full(layout.ACTION_SIZE, np.nan), "NaN or inf"),
    (np.full(layout.ACTION_SIZE + 1, 0.0), "shape"),
    (np.full(layout.ACTION_SIZE, 1.5), r"\[-1, 1\]"),
    (np.r_[np.zeros(layout.ACTION_SIZE - 1), np.inf], "indices \\[11\\]"),
])
def test_bad_actions_raise_naming_the_problem(action, message):
    env = gym.make("BilateralActive-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.step(action)
