"""One iPAM episode at fixed gains, and its performance measures: the one rollout that the Table IV
report (benchmarks/reports/ipam_report.py) and the patients' records (records.py) both run.

The measures are 004's comparison of the movement achieved with the one prescribed: per joint, the
true arm coordinates (MuJoCo) minus the prescribed movement q_p at every 500 Hz tick, RMS and max abs
over the episode, in 004's units (mm for d1, d2; degrees for theta3-theta6).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from .arm_model import PRISMATIC
from .env import IpamEnv

ERROR_UNITS = tuple("mm" if p else "deg" for p in PRISMATIC)
TO_REPORT_UNITS = np.where(PRISMATIC, 1000.0, 180.0 / np.pi)   # m -> mm, rad -> deg


class Episode(NamedTuple):
    """What one episode did, per 500 Hz tick ((n, 6) m and rad)."""

    q_true: np.ndarray
    q_prescribed: np.ndarray
    steps: int                 # env steps (scheduler periods) run
    stop: dict | None          # info["stop"]: kind, reason, time; None when the movement completed
    duration: float            # s of movement run (to the stop's end, or the whole movement)
    elapsed: float             # wall-clock s of the steps


def assistance_action(env: IpamEnv, damping: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
    """The env's action (float32, as its action space) for per-joint gains (c, k) in SI; ValueError for
    gains outside the action's ranges. For a Table IV case this is ``env.table_iv_action``'s action."""
    u_c, u_k = env.cfg.assistance.actions(np.asarray(damping, float), np.asarray(stiffness, float))
    return np.concatenate([u_c, u_k]).astype(np.float32)


def run_fixed(env: IpamEnv, action: np.ndarray, seed: int) -> Episode:
    """Reset with ``seed`` and step the whole movement with one action (until a stop completes)."""
    return run_policy(env, lambda obs: action, seed)


def run_policy(env: IpamEnv, act: Callable[[np.ndarray], np.ndarray], seed: int) -> Episode:
    """Reset with ``seed`` and step the whole movement with ``act(obs)`` (until a stop completes)."""
    obs, _ = env.reset(seed=seed)
    q_true, q_p, steps, stop, start = [], [], 0, None, time.perf_counter()
    for _ in range(env.n_nominal):
        obs, _, terminated, _, info = env.step(act(obs))
        q_true.append(env.last_log.q_true)
        q_p.append(env.last_log.q_prescribed)
        steps += 1
        if terminated:
            stop = info["stop"]
            break
    elapsed = time.perf_counter() - start
    return Episode(np.vstack(q_true), np.vstack(q_p), steps, stop, env.state.tick * env.physics.dt, elapsed)


def tracking_errors(q_true: np.ndarray, q_prescribed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(RMS, max abs) per joint of q_true - q_prescribed over the ticks, mm (d1, d2) and deg."""
    err = (np.asarray(q_true) - np.asarray(q_prescribed)) * TO_REPORT_UNITS
    return np.sqrt(np.mean(err**2, axis=0)), np.abs(err).max(axis=0)
