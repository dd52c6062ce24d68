"""The longer force history of observation v2 (layout.py), as a robot controller keeps it from its F/T samples.

Observation v1 carries one force sample and its derivative per loop step (000 Fig. 3's inputs), which
tells a move from a hold only over a step. The learnability probe (agents/probe.py) found the hold read
as a move and spasms missed; a controller that reads its sensor at 10 Hz can also keep, at no cost:

- ``force_slow``: the force through a first-order low-pass of time constant ``tau`` (1 s): what the
  patient holds against, beside the sample that also carries the move's transients;
- ``dforce_rms``: the root mean square of the force's rate over the same time constant (an
  exponentially weighted mean of its square): bursts of force change, the stretch reflex's catch and
  clonus (Lance 1980's velocity-dependent tone), beside the quiet of a hold.

Both start at rest (zero) at the reset, as the tared sensors do.
"""

from __future__ import annotations

import math

import numpy as np

TAU_S = 1.0   # s: a hold and a spasm last seconds (configs/patient.yaml), a move's transient less


class ForceHistory:
    """Per arm and axis, the low-passed force and the RMS of its rate, updated once per loop step."""

    def __init__(self, dt: float, tau: float = TAU_S) -> None:
        self.alpha = 1.0 - math.exp(-dt / tau)   # the exact discrete first order at the loop's period
        self.reset()

    def reset(self) -> None:
        self.force_slow = np.zeros((2, 3))
        self.dforce_ms = np.zeros((2, 3))

    def update(self, force: np.ndarray, dforce: np.ndarray) -> None:
        self.force_slow += self.alpha * (force - self.force_slow)
        self.dforce_ms += self.alpha * (np.square(dforce) - self.dforce_ms)

    @property
    def dforce_rms(self) -> np.ndarray:
        return np.sqrt(self.dforce_ms)
