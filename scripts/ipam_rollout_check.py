"""Every tick of iPAM rollouts, to hold a refactor of the iPAM env to bit-identity (issue 23).

For P50M, P05F and P95M under the all-zero action, Table IV cases 1 and 2, seeded uniform random
actions and a patient stop (case 2, pressed at 1.5 s): every field of every tick's loop.TickLog (arm
coordinates, estimate, demand, prescribed, joint forces, cuff forces, residual, robot targets, bounded,
mode), every observation, reward and the info's numbers. Run ``dump`` at each commit (from its root),
then ``compare``: arrays must be equal bit for bit, rewards and info within 1e-12 (printed where not
bit-equal).

    PYTHONPATH=. python scripts/ipam_rollout_check.py dump /tmp/old.npz   # at the old commit
    PYTHONPATH=. python scripts/ipam_rollout_check.py dump /tmp/new.npz   # at the new one
    python scripts/ipam_rollout_check.py compare /tmp/old.npz /tmp/new.npz
"""

from __future__ import annotations

import sys

import gymnasium as gym
import numpy as np

SUBJECTS = ("P50M", "P05F", "P95M")
ACTIONS = ("zeros", "case1", "case2", "random", "stop")
INFO_SCALARS = ("ik_residual", "demand_bounded_ticks", "shoulder_flexion_deg", "elbow_flexion_deg",
                "reward_tracking", "reward_stop")
INFO_ARRAYS = ("q_true", "q_est", "q_demand", "orthosis_force", "joint_force", "damping", "stiffness")
NUMERIC_TOLERANCE = 1e-12   # rewards and info (the brief's bound; every run so far was bit-equal)


def rollout(subject: str, kind: str) -> dict[str, np.ndarray]:
    import bilateral_env  # noqa: F401
    from bilateral_env.ipam.env import table_iv_action

    env = gym.make("IpamHandToMouth-v1", subject=subject, patient_stop_time=1.5 if kind == "stop" else None)
    u = env.unwrapped
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(123)
    fixed = {"zeros": np.zeros(12, np.float32), "case1": table_iv_action(u.cfg, 1),
             "case2": table_iv_action(u.cfg, 2), "stop": table_iv_action(u.cfg, 2)}.get(kind)
    logs, observations, rewards, infos = [u.last_log], [obs], [], []
    for _ in range(u.n_nominal):
        action = fixed if fixed is not None else rng.uniform(-1, 1, 12).astype(np.float32)
        obs, reward, terminated, truncated, info = env.step(action)
        logs.append(u.last_log)
        observations.append(obs)
        rewards.append(reward)
        infos.append(np.concatenate([[info[k] for k in INFO_SCALARS], *(info[k] for k in INFO_ARRAYS)]))
        if terminated or truncated:
            break
    out = {f: np.concatenate([getattr(log, f) for log in logs]) for f in u.last_log._fields}
    out.update(obs=np.array(observations), reward=np.array(rewards), info=np.array(infos, float),
               stop=np.array(repr(info["stop"])))
    return out


def dump(path: str) -> None:
    arrays = {}
    for subject in SUBJECTS:
        for kind in ACTIONS:
            arrays.update({f"{subject}/{kind}/{name}": a for name, a in rollout(subject, kind).items()})
            print(subject, kind, len(arrays[f"{subject}/{kind}/reward"]), "steps", file=sys.stderr)
    np.savez(path, **arrays)


def compare(old_path: str, new_path: str) -> int:
    old, new = np.load(old_path), np.load(new_path)
    if sorted(old.files) != sorted(new.files):
        print("different rollouts:", sorted(set(old.files) ^ set(new.files)))
        return 1
    differ = 0
    for key in sorted(old.files):
        a, b = old[key], new[key]
        same_shape = a.shape == b.shape
        equal = same_shape and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
        if not equal and key.endswith(("/reward", "/info")) and same_shape:
            close = np.allclose(a, b, rtol=0.0, atol=NUMERIC_TOLERANCE, equal_nan=True)
            print(f"{key}: not bit-equal, max |diff| {np.nanmax(np.abs(a - b)):.3g} (within 1e-12: {close})")
            equal = close
        if not equal:
            print(f"{key}: DIFFERS")
            differ += 1
    print(f"{len(old.files)} arrays compared, {differ} differ")
    return int(differ > 0)


if __name__ == "__main__":
    if sys.argv[1:2] == ["dump"] and len(sys.argv) == 3:
        dump(sys.argv[2])
    elif sys.argv[1:2] == ["compare"] and len(sys.argv) == 4:
        sys.exit(compare(sys.argv[2], sys.argv[3]))
    else:
        sys.exit(__doc__)
