"""``bilateral-bench perf``: env speed beside the physics floor, memory, and the fuzzy inference.

For each env, in one run and alternating every 10 env steps so that machine noise hits both alike:
- the env: ``step`` with the fixed-gain action (steps/s, simulated s per wall s);
- the physics floor: a bare loop of ``mj_step`` on the same MjModel for the same number of substeps
  and the same motion (each period replayed from the env's recorded state; see _time_interleaved),
  and beside it the static floor, stepping the reset state where nothing moves.
Medians over ``--repeats`` runs of ``--steps`` steps, and the median of their ratios (issue 2 section
10: env <= 1.5 x floor, >= 50 x real time at the 500 Hz servo). Beside the wall-clock ratio, the same
ratio of this thread's CPU time (``time.thread_time``): on a loaded machine the wall clock also counts
the slices other processes take from this one, in whichever block they fall, and the CPU clock does not.
Peak memory is the max RSS of a fresh process that imports only the env (no torch), makes one env and
runs one episode. Then the fuzzy
inference beside scikit-fuzzy (benchmarks/perf/fuzzy.py), and the cost of recording
(benchmarks/perf/recording.py).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

PERF_IDS = ("BilateralPassive-v0", "BilateralActive-v0", "BilateralSelfMimic-v0", "BilateralSelfCooperative-v0",
            "IpamHandToMouth-v1")
MEMORY_SCRIPT = """
import sys, numpy as np, gymnasium as gym, bilateral_env
env = gym.make(sys.argv[1]); env.reset(seed=0)
a = np.zeros(env.action_space.shape, np.float32)
for _ in range(env.unwrapped.n_nominal): env.step(a)
assert 'torch' not in sys.modules
# VmHWM, the peak RSS of this process image: ru_maxrss would carry the parent's over fork and exec
print(next(int(line.split()[1]) for line in open('/proc/self/status') if line.startswith('VmHWM')) / 1024)
"""


def replay_period(model, data, state, spec, n_sub: int) -> None:
    """The floor's period: ``data`` set to ``state`` (of kind ``spec``), then ``n_sub`` bare ``mj_step``."""
    import mujoco

    mujoco.mj_setState(model, data, state, spec)
    for _ in range(n_sub):
        mujoco.mj_step(model, data)


def _time_interleaved(env, steps: int, block: int) -> tuple[float, float, float, float, float]:
    """Wall time of ``steps`` env steps and of the physics floor, alternating in blocks of ``block`` env
    steps so that both see the same machine load. Returns (env, floor, static floor, env CPU, floor CPU)
    seconds (CPU: this thread's, time.thread_time).

    The floor is a bare loop of ``mj_step``, ``n_substeps`` per env step, on the same MjModel from the
    env's own states: before each env step its full integration state (positions, velocities, actuator
    states, solver warm start, controls and applied forces; mjSTATE_INTEGRATION) is recorded, and the
    floor replays each period from it with those inputs held (:func:`replay_period`). The env changes
    the servo commands and the patient's torques inside a period, so a replayed period does not end in
    the env's next state; each period restarts from the env's, so the floor never drifts away from the
    env's motion (tests/test_perf.py holds both). The static floor steps a copy of the
    reset state instead, where nothing moves and the constraint solver has no work (kept for
    reference: it is cheaper than the same scene in motion).
    """
    import mujoco
    import numpy as np

    u = env.unwrapped
    model, data, n_sub = u.physics.model, u.physics.data, substeps(env)
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    action = np.zeros(env.action_space.shape, np.float32)
    env.reset(seed=0)
    replay, static = mujoco.MjData(model), mujoco.MjData(model)
    mujoco.mj_copyData(static, model, data)
    states = np.empty((block, mujoco.mj_stateSize(model, spec)))
    env_s = floor_s = static_s = env_cpu = floor_cpu = 0.0
    for start in range(0, steps, block):
        n = min(block, steps - start)
        for k in range(n):
            mujoco.mj_getState(model, data, states[k], spec)
            t0, c0 = time.perf_counter(), time.thread_time()
            env.step(action)
            env_s, env_cpu = env_s + time.perf_counter() - t0, env_cpu + time.thread_time() - c0
        t0, c0 = time.perf_counter(), time.thread_time()
        for k in range(n):
            replay_period(model, replay, states[k], spec, n_sub)
        t1, c1 = time.perf_counter(), time.thread_time()
        for _ in range(n * n_sub):
            mujoco.mj_step(model, static)
        t2 = time.perf_counter()
        floor_s, floor_cpu = floor_s + t1 - t0, floor_cpu + c1 - c0
        static_s += t2 - t1
    return env_s, floor_s, static_s, env_cpu, floor_cpu


def substeps(env) -> int:
    """Physics steps per env step, from the control period and the MuJoCo timestep."""
    u = env.unwrapped
    n = round(u.dt / u.physics.model.opt.timestep)
    if n < 1 or abs(n * u.physics.model.opt.timestep - u.dt) > 1e-9 * u.dt:
        raise ValueError(f"the control period {u.dt} s is not a whole number of physics steps "
                         f"({u.physics.model.opt.timestep} s)")
    return n


def measure_env(env_id: str, steps: int, repeats: int, block: int = 10) -> dict:
    import gymnasium as gym

    import bilateral_env  # noqa: F401

    env = gym.make(env_id)
    u = env.unwrapped
    steps = min(steps, u.n_nominal)
    _time_interleaved(env, min(steps, 2 * block), block)   # warm-up: first calls load the compiled kernels
    runs = [_time_interleaved(env, steps, block) for _ in range(repeats)]
    env_times, floor_times, static_times = ([r[i] for r in runs] for i in range(3))
    ratios = [r[0] / r[1] for r in runs]
    cpu_ratios = [r[3] / r[4] for r in runs]
    env_s, floor_s = statistics.median(env_times), statistics.median(floor_times)
    static_s = statistics.median(static_times)
    sim_s = steps * u.dt
    return {"env_id": env_id, "steps": steps, "substeps": substeps(env), "env_wall_s": env_s,
            "floor_wall_s": floor_s, "static_floor_wall_s": static_s, "env_steps_per_s": steps / env_s,
            "env_realtime": sim_s / env_s, "floor_steps_per_s": steps / floor_s, "floor_realtime": sim_s / floor_s,
            "static_floor_realtime": sim_s / static_s, "ratio": statistics.median(ratios), "ratios": ratios,
            "cpu_ratio": statistics.median(cpu_ratios), "cpu_ratios": cpu_ratios,
            "static_ratio": statistics.median([r[0] / r[2] for r in runs]),
            "episode_s": u.n_nominal * u.dt, "episode_wall_s": u.n_nominal * env_s / steps}


def measure_memory(env_id: str) -> float:
    # A process that does not render needs no offscreen GL stack: MuJoCo loads the one MUJOCO_GL names
    # at import (OSMesa: about 60 MB more), so the measured env runs without it.
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    out = subprocess.run([sys.executable, "-c", MEMORY_SCRIPT, env_id], capture_output=True, text=True, check=True,
                         env=env)
    return float(out.stdout.strip().splitlines()[-1])


def format_env_rows(rows: list[dict]) -> str:
    lines = ["| env | steps/s | sim s / wall s | floor steps/s | floor sim s / wall s | env / floor | "
             "env / floor (CPU) | static floor sim s / wall s (env / it) | episode wall (s) | peak RSS (MB) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['env_id']} | {r['env_steps_per_s']:.0f} | {r['env_realtime']:.1f} | "
                     f"{r['floor_steps_per_s']:.0f} | {r['floor_realtime']:.1f} | {r['ratio']:.2f} | "
                     f"{r['cpu_ratio']:.2f} | "
                     f"{r['static_floor_realtime']:.1f} ({r['static_ratio']:.2f}) | "
                     f"{r['episode_wall_s']:.2f} ({r['episode_s']:.0f} s simulated) | {r.get('peak_rss_mb', 0):.0f} |")
    return "\n".join(lines)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--envs", nargs="+", default=list(PERF_IDS), help="env ids to time")
    parser.add_argument("--steps", type=int, default=300, help="env steps per timing block (default 300)")
    parser.add_argument("--repeats", type=int, default=5, help="timing blocks; medians are reported")
    parser.add_argument("--no-fuzzy", action="store_true", help="skip the fuzzy-inference benchmark")
    parser.add_argument("--no-recording", action="store_true", help="skip the recording-overhead benchmark")
    parser.add_argument("--json", help="also write the figures to this JSON file")


def main(args: argparse.Namespace) -> int:
    from engine.atomic import atomic_write_bytes, check_output_file

    if args.json:
        check_output_file(args.json, "--json")
    rows = []
    for env_id in args.envs:
        row = measure_env(env_id, args.steps, args.repeats)
        row["peak_rss_mb"] = measure_memory(env_id)
        rows.append(row)
    print(format_env_rows(rows))
    result = {"envs": rows}
    if not args.no_fuzzy:
        from benchmarks.perf.fuzzy import format_fuzzy_perf, run_fuzzy_perf

        fuzzy = run_fuzzy_perf()
        print()
        print(format_fuzzy_perf(fuzzy))
        result["fuzzy"] = fuzzy
    if not args.no_recording:
        from benchmarks.perf.recording import format_recording_perf, run_recording_perf

        recording = run_recording_perf()
        print()
        print(format_recording_perf(recording))
        result["recording"] = recording
    if args.json:
        atomic_write_bytes(Path(args.json), json.dumps(result, indent=2, default=float).encode())
    return 0
