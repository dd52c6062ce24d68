"""Measure the patient model's stability limits, from which configs/patient.yaml's bounds are derived.

The affected arm's stretch reflex (spasticity: a delayed velocity feedback, patient.spasticity) and the
hand's delayed impedance (patient.hand_force) can self-oscillate when their gains are high. For each
parameter, bisection finds the smallest value at which an episode of ``--steps`` steps held by the
nominal (U = 0) or the stiffest (U = +1) robot ends in a protective stop, every other parameter at
its shipped value except the threshold of the reflex at its most sensitive (0 rad/s); and the lowest
constant damping at which U = -1 does not stop (``damping_floor``: the coupled loop at the action
range's floor):

    python scripts/stability_limits.py --steps 100

The shipped bounds sit below the measured limits (configs/patient.yaml says by how much), and
tests/test_stability.py runs episodes at the bounds.
"""

from __future__ import annotations

import argparse
import dataclasses

import gymnasium as gym
import numpy as np

import bilateral_env  # noqa: F401


def _lowest_damping(x: float) -> dict:
    """The action's damping range starting at x (U = -1 is then B = x)."""
    from bilateral_env.physics import default_configs

    cfg = default_configs()
    return {"configs": dataclasses.replace(cfg, admittance=dataclasses.replace(cfg.admittance,
                                                                               damping_range=(x, 3000.0)))}


HELD = (0.0, 1.0)   # the patient's own loops, held by the nominal and the stiffest robot
LIMP = (-1.0,)      # the coupled loop at the action range's floor
def _stage5_reflex(gain: float) -> dict:
    """Stage 5's reflex at ``gain`` and threshold 0, past the config's bound (dataclasses.replace does
    not validate: this script measures where the bound must lie)."""
    from bilateral_env.physics import default_configs

    cfg = default_configs()
    stage = dataclasses.replace(cfg.patient.stage(5), spasticity_gain=gain, spasticity_threshold=0.0)
    patient = dataclasses.replace(cfg.patient, stages={**cfg.patient.stages, "5": stage})
    return {"configs": dataclasses.replace(cfg, patient=patient)}


PROBES = {
    # parameter -> (env kwargs at a value x, search interval, whether the stop lies above the limit, actions)
    "spasticity_gain": (lambda x: _stage5_reflex(x), (0.0, 20.0), True, HELD),
    "hand_stiffness": (lambda x: {"patient": {"voluntary": {"hand_stiffness": x}}}, (100.0, 5000.0), True, HELD),
    # the lowest constant damping the coupled patient-robot loop tolerates (the action range's floor)
    "damping_floor": (_lowest_damping, (20.0, 400.0), False, LIMP),
}
ENV_IDS = ("BilateralPassive-v1", "BilateralActive-v1", "BilateralSelfMimic-v1")


def stops(env_id: str, kwargs: dict, steps: int, actions: tuple[float, ...], seed: int = 0) -> str | None:
    """The first protective stop within ``steps`` under any of the constant ``actions``, or None."""
    for u in actions:
        env = gym.make(env_id, stage=5, **kwargs)
        env.reset(seed=seed)
        action = np.full(env.action_space.shape, u, np.float32)
        for _ in range(steps):
            _, _, terminated, _, info = env.step(action)
            if terminated:
                return f"U={u:+.0f}: {info['safety_stop']}"
    return None


def limit(env_id: str, name: str, steps: int, tol: float) -> tuple[float, str | None]:
    """The value where stops begin: above it (``unstable_above``) or below it (the damping floor)."""
    make, (lo, hi), unstable_above, actions = PROBES[name]
    stable_end, unstable_end = (lo, hi) if unstable_above else (hi, lo)
    if stops(env_id, make(unstable_end), steps, actions) is None:
        return unstable_end, None   # stable over the whole interval
    reason = None
    while abs(unstable_end - stable_end) > tol * max(abs(unstable_end), 1.0):
        mid = (stable_end + unstable_end) / 2
        r = stops(env_id, make(mid), steps, actions)
        if r is None:
            stable_end = mid
        else:
            unstable_end, reason = mid, r
    return unstable_end, reason


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--tol", type=float, default=0.05)
    parser.add_argument("--params", nargs="+", default=list(PROBES), choices=list(PROBES))
    args = parser.parse_args()
    for name in args.params:
        for env_id in ENV_IDS:
            value, reason = limit(env_id, name, args.steps, args.tol)
            print(f"{name:16s} {env_id:24s} limit {value:8.3g}  ({reason or 'stable up to the interval end'})")


if __name__ == "__main__":
    main()
