"""The robots' command link and low-level servo timing (000 II.A: a LabVIEW PC on Windows drives the
master over TCP, and the master drives the slave over Modbus TCP).

Each loop period a new joint target reaches each robot after a latency: a base latency plus, now and
then, a timing hiccup of the non-real-time PC. Like UR's servoj(q, t), a command that arrives is
executed as a linear ramp from where the servo target is to the new target over one control period.
A command that comes late finds the target past its last goal: the servo keeps the ramp's velocity
until then (servoj's lookahead smooths the same gap) rather than stopping dead, which would jerk the
strapped arm. The slave's command passes through the master, so its latency adds the Modbus hop.

The ramp runs inside MuJoCo's integrated-velocity actuators (activation = target, control = its
rate), so a 500 Hz servo needs nothing per substep; the 125 Hz (CB3 servoj) option holds each target
for 8 ms instead. The ramp (ramp_position, servo_tick) is compiled and runs inside the compiled
substep loop (substeps.simulate_period).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numba import njit

from .config import bounds


@dataclass(frozen=True)
class LinkTiming:
    """configs/physics.yaml ``link``: latencies in s (stated assumptions, calibrated in issue 4)."""

    master_latency: float = field(metadata=bounds(0.0, 0.05))
    slave_extra_latency: float = field(metadata=bounds(0.0, 0.05))
    hiccup_probability: float = field(metadata=bounds(0.0, 1.0))
    hiccup_max: float = field(metadata=bounds(0.0, 0.08))


def draw_latencies(timing: LinkTiming, rng: np.random.Generator) -> tuple[float, float]:
    """(master, slave) latencies of this period's commands, each below ``master_latency`` +
    ``slave_extra_latency`` + 2 ``hiccup_max``."""
    hiccup = (rng.random(2) < timing.hiccup_probability).tolist()
    size = rng.uniform(0.0, timing.hiccup_max, 2).tolist()
    extra = [s if h else 0.0 for h, s in zip(hiccup, size)]
    master = timing.master_latency + extra[0]
    return master, master + timing.slave_extra_latency + extra[1]


def arrival_substeps(timing: LinkTiming, rng: np.random.Generator, timestep: float, n_substeps: int) -> np.ndarray:
    """Substep at which each robot's command of this period arrives (2,), within the period."""
    latencies = draw_latencies(timing, rng)
    return np.array([min(int(math.ceil(latency / timestep - 1e-9)), n_substeps - 1) for latency in latencies])


class ServoRamps(NamedTuple):
    """Both robots' servoj ramps (written in place by servo_tick) and where they act in MuJoCo."""

    start: np.ndarray      # (2, 6) rad, the ramp's start
    target: np.ndarray     # (2, 6) rad, its goal
    t0: np.ndarray         # (2,) s, its start time
    duration: float        # s, one control period
    act_adr: np.ndarray    # (12,) the position servos' activations (the integrated targets)
    ctrl_idx: np.ndarray   # (12,) their controls (the targets' rates)

    @staticmethod
    def holding(q: np.ndarray, duration: float, act_adr: np.ndarray, ctrl_idx: np.ndarray) -> ServoRamps:
        """Ramps at rest on the joint targets ``q`` (12,)."""
        return ServoRamps(q.reshape(2, 6).copy(), q.reshape(2, 6).copy(), np.zeros(2), duration, act_adr, ctrl_idx)


@njit(cache=True)
def ramp_position(start, target, t0, duration, t, out):
    """The command ramp at time t: start + (target - start) max((t - t0) / duration, 0), which keeps
    the ramp's velocity past its goal until the next command arrives."""
    s = max((t - t0) / duration, 0.0)
    for j in range(start.shape[0]):
        out[j] = start[j] + (target[j] - start[j]) * s


@njit(cache=True)
def servo_tick(i, t, arrivals, q_new, ramps, act, ctrl, held):
    """At substep i: commands arriving now restart their robot's ramp from where its target is (servoj);
    at 500 Hz the arriving robot's actuators take the ramp (activation = target, control = rate), at
    125 Hz both robots' targets are set and held (zero rate)."""
    here = np.empty(6)
    for r in range(2):
        if arrivals[r] != i:
            continue
        ramp_position(ramps.start[r], ramps.target[r], ramps.t0[r], ramps.duration, t, here)
        ramps.start[r] = here
        ramps.target[r] = q_new[6 * r:6 * r + 6]
        ramps.t0[r] = t
        if not held:
            for j in range(6):
                act[ramps.act_adr[6 * r + j]] = ramps.start[r, j]
                ctrl[ramps.ctrl_idx[6 * r + j]] = (ramps.target[r, j] - ramps.start[r, j]) / ramps.duration
    if held:
        for r in range(2):
            ramp_position(ramps.start[r], ramps.target[r], ramps.t0[r], ramps.duration, t, here)
            for j in range(6):
                act[ramps.act_adr[6 * r + j]] = here[j]
                ctrl[ramps.ctrl_idx[6 * r + j]] = 0.0
