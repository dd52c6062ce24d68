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
for 8 ms instead. The ramp's arithmetic is kernels.ramp_position, applied in the compiled substep loop
(kernels.simulate_period).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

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
