"""The compiled loop of one control period: MuJoCo's substeps with the patient, the servo and the sensing.

One call per 10 Hz step: ``n_substeps`` calls of mj_step (through its C address, from compiled code),
with the patient's neural ticks (patient.patient_tick) every ``neural_hold`` substeps from the first,
the robots' command arrivals (servo.servo_tick) and, at 125 Hz, the servo's own ticks; every
substep's sensordata goes to a buffer; then measure_period runs the F/T sensor model
(sensors.py) and the watchdog scan (safety.py) over the buffer. Each piece is computed by the module
of its model; this module only sequences them. Every argument is a named record.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np
from numba import njit

from .algebra import rotate_into
from .mujoco_c import MJ_STEP, call_model_data
from .patient import patient_tick
from .safety import watchdog_scan
from .sensors import handle_forces, sensor_filter
from .servo import servo_tick


class MjViews(NamedTuple):
    """MjModel/MjData as the compiled loop sees them: mj_step's address (an argument, since a compiled
    constant would outlive the process that loaded the library), the structs' addresses, and the NumPy
    views of the MjData arrays the loop reads and writes (the same memory mj_step writes)."""

    step_address: int
    model_address: int
    data_address: int
    qpos: np.ndarray
    qvel: np.ndarray
    site_xpos: np.ndarray
    xpos: np.ndarray
    cdof: np.ndarray
    subtree_com: np.ndarray
    qfrc_applied: np.ndarray
    act: np.ndarray
    ctrl: np.ndarray
    sensordata: np.ndarray
    qfrc_gravcomp: np.ndarray

    @staticmethod
    def of(model: mujoco.MjModel, data: mujoco.MjData) -> MjViews:
        return MjViews(MJ_STEP, model._address, data._address, data.qpos, data.qvel, data.site_xpos, data.xpos,
                       data.cdof, data.subtree_com, data.qfrc_applied, data.act, data.ctrl, data.sensordata,
                       data.qfrc_gravcomp)


class PeriodTiming(NamedTuple):
    n_substeps: int
    h: float              # s, the physics timestep
    t0: float             # s, the period's start
    neural_hold: int      # substeps per patient tick
    servo_hold: int       # substeps per servo tick (1 at 500 Hz)
    servo_phase: int      # first substep of a servo tick in this period (125 Hz)


class SensorChannels(NamedTuple):
    """Index arrays into sensordata (so a buffer of substeps (n, nsensordata) slices in one go)."""

    force: np.ndarray             # (2, 3) the F/T sensors' force, site frame
    ft_quat: np.ndarray           # (2, 4) the sensor sites' orientation
    grip_pos: np.ndarray          # (2, 3) the handles' grip centres
    grip_vel: np.ndarray          # (2, 3)
    robot_q: np.ndarray           # (12,)
    robot_qd: np.ndarray          # (12,)
    affected_posture: np.ndarray  # (8,) the affected arm's posture (arm.py)


class SensingState(NamedTuple):
    """The period's sensing: the F/T model's episode state and noise, and the buffers it fills."""

    tare: np.ndarray          # (2, 3)
    bias: np.ndarray          # (2, 3)
    noise: np.ndarray         # (n, 2, 3) this period's
    alpha: float              # the low-pass coefficient
    filter_state: np.ndarray  # (2, 3), updated
    force_world: np.ndarray   # (n, 2, 3) out: the patient's push on each handle, untared
    positions: np.ndarray     # (n + 1, 2, 3): row 0 the previous period's last handle position; filled
    mirror_R: np.ndarray      # (3, 3) the slave's free vectors into the master's frame


@njit(cache=True)
def measure_period(sens, channels, sensing, limits):
    """One period's sensing over the substep buffer ``sens`` (n, nsensordata): the handle forces of every
    substep, the sensor model's filtered reading, and the watchdog scan.

    Returns (measured force, true force, substep, check, value): the forces (2, 3) at the period's end
    in the master's frame (the slave's through the mirror rotation), the measured one filtered, the
    true one tared; substep is -1 when no limit is broken.
    """
    n = sens.shape[0]
    force_world, positions = sensing.force_world, sensing.positions
    handle_forces(sens, channels.force, channels.ft_quat, force_world)
    filtered = sensor_filter(force_world, sensing.tare, sensing.bias, sensing.noise, sensing.alpha,
                             sensing.filter_state)
    tared = np.empty((n, 2, 3))
    robot_q = np.empty((n, channels.robot_q.shape[0]))
    robot_qd = np.empty((n, channels.robot_qd.shape[0]))
    posture = np.empty((n, channels.affected_posture.shape[0]))
    for t in range(n):
        for r in range(2):
            for a in range(3):
                tared[t, r, a] = force_world[t, r, a] - sensing.tare[r, a]
                positions[t + 1, r, a] = sens[t, channels.grip_pos[r, a]]
        for j in range(channels.robot_q.shape[0]):
            robot_q[t, j] = sens[t, channels.robot_q[j]]
        for j in range(channels.robot_qd.shape[0]):
            robot_qd[t, j] = sens[t, channels.robot_qd[j]]
        for j in range(channels.affected_posture.shape[0]):
            posture[t, j] = sens[t, channels.affected_posture[j]]
    substep, check, value = watchdog_scan(tared, positions, robot_q, robot_qd, posture, limits)
    measured, true = np.empty((2, 3)), np.empty((2, 3))
    measured[0], true[0] = filtered[0], tared[n - 1, 0]
    rotate_into(sensing.mirror_R, filtered[1], measured[1])
    rotate_into(sensing.mirror_R, tared[n - 1, 1], true[1])
    return measured, true, substep, check, value


@njit(cache=True)
def simulate_period(mj, timing, sens_buf, arrivals, q_new, ramps, tick, arms, sensed, patient, state, channels,
                    sensing, limits):
    """One loop period of physics and sensing (the module docstring): returns (neural ticks done, then
    measure_period's results). ``arrivals`` (2,) are the substeps at which each robot's command
    ``q_new`` (12,) arrives (servo.arrival_substeps); ``tick`` the patient's next tick.

    A MuJoCo error inside mj_step (only an arena overflow, which a scene without contacts cannot reach
    after its first step) would end the process instead of raising.
    """
    held = timing.servo_hold > 1
    ticks = 0
    for i in range(timing.n_substeps):
        if i % timing.neural_hold == 0:
            patient_tick(tick + ticks, mj, arms, sensed, patient, state)
            ticks += 1
        servo_due = held and i >= timing.servo_phase and (i - timing.servo_phase) % timing.servo_hold == 0
        if servo_due or i == arrivals[0] or i == arrivals[1]:
            servo_tick(i, timing.t0 + i * timing.h, arrivals, q_new, ramps, mj.act, mj.ctrl, held)
        call_model_data(mj.step_address, mj.model_address, mj.data_address)
        sens_buf[i] = mj.sensordata
    measured, true, substep, check, value = measure_period(sens_buf, channels, sensing, limits)
    return ticks, measured, true, substep, check, value
