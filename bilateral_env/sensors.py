"""The six-axis force/torque sensors between each robot's flange and handle (000 Fig. 1).

MuJoCo's force sensor reads the force the sensor body exerts on the handle, in the sensor site's
frame; the patient's push on the handle is its opposite, rotated into the world. The sensor model
then gives what the controller sees at the servo rate: the reading less the tare taken at rest (as
an F/T sensor is zeroed before use), plus a bias drawn per episode (drift since the tare) and white
noise per sample, through a first-order low-pass (the sensor's own filter, ``filter_cutoff``).
The tare also removes the handle's weight, which the sensor carries.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from .algebra import quat_rotate
from .config import bounds


@dataclass(frozen=True)
class SensorModel:
    """configs/patient.yaml ``sensor`` (varied per training patient, agents/population.py)."""

    noise_std: float = field(metadata=bounds(0.0, 20.0))       # N, per sample
    bias_std: float = field(metadata=bounds(0.0, 20.0))        # N, drawn per episode and axis
    filter_cutoff: float = field(metadata=bounds(0.1, 250.0))  # Hz
    # N, world frame, added to both sensors' drawn bias every episode: a known miscalibration (an
    # uncompensated tool mass after taring), for evaluation under shift (benchmarks/shift.py); 0 in the
    # shipped config, so the drawn bias alone is the nominal sensor.
    bias_offset: tuple[float, float, float] = field(default=(0.0, 0.0, 0.0), metadata=bounds(-20.0, 20.0))


class ForceSensors:
    """Both sensors' episode state: tare, bias, the low-pass filter's state and its coefficient."""

    def __init__(self, cfg: SensorModel, timestep: float):
        self.cfg = cfg
        self.alpha = 1.0 - math.exp(-2 * math.pi * cfg.filter_cutoff * timestep)   # first order at the servo rate
        self.tare = np.zeros((2, 3))
        self.bias = np.zeros((2, 3))
        self.filter_state = np.zeros((2, 3))

    def draw_bias(self, rng: np.random.Generator) -> None:
        self.bias = rng.normal(0.0, self.cfg.bias_std, (2, 3)) + np.asarray(self.cfg.bias_offset)

    def draw_noise(self, rng: np.random.Generator, n_samples: int) -> np.ndarray:
        return rng.normal(0.0, self.cfg.noise_std, (n_samples, 2, 3))

    def reset_filter(self) -> None:
        self.filter_state = np.zeros((2, 3))


@njit(cache=True)
def handle_forces(sens, force_idx, quat_idx, out):
    """The patient's force on each handle, world frame, for every sample of a sensordata buffer (n, 2, 3)."""
    f_site = np.empty(3)
    quat = np.empty(4)
    rotated = np.empty(3)
    for t in range(sens.shape[0]):
        for r in range(2):
            for a in range(3):
                f_site[a] = sens[t, force_idx[r, a]]
            for a in range(4):
                quat[a] = sens[t, quat_idx[r, a]]
            quat_rotate(quat, f_site, rotated)
            for a in range(3):
                out[t, r, a] = -rotated[a]


@njit(cache=True)
def sensor_filter(force, tare, bias, noise, alpha, state):
    """The sensor model over a buffer of samples: reading = force - tare + bias + noise, then the
    low-pass y = alpha x + (1 - alpha) y_prev in scipy.signal.lfilter's transposed form (``state``
    (2, 3) = (1 - alpha) y_prev, updated). Returns the last output (2, 3)."""
    y = np.empty((2, 3))
    for t in range(force.shape[0]):
        for r in range(2):
            for a in range(3):
                x = force[t, r, a] - tare[r, a] + bias[r, a] + noise[t, r, a]
                y[r, a] = alpha * x + state[r, a]
                state[r, a] = (1.0 - alpha) * y[r, a]
    return y
