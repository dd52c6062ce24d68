"""CPU time per collection step of a distillation run (issue 21, item 4: where DAgger's collection loses
to the teacher-stepped rate): the run's VecEnv stepped by the teacher's labels; by them with the
student's forward pass computed beside and discarded; and by the student. Two rounds, this process's
CPU time, after 32 untimed steps.

    python scripts/student_step_cost.py runs/distill_spastic_active_seed0
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from agents.config import DistillConfig
from agents.distill import TEACHER_ACTION, ActorSnapshot, StudentInput, make_vec_env, next_labels

MODES = ("teacher", "teacher+forward", "student")


def ms_per_step(venv, student: ActorSnapshot, mode: str, steps: int, seed: int) -> float:
    venv.seed(seed)
    windows = venv.reset()
    labels = np.stack([info[TEACHER_ACTION] for info in venv.reset_infos])
    for i in range(32 + steps):
        if i == 32:
            begin = time.process_time()
        own = student(windows) if mode != "teacher" else None
        action = own if mode == "student" else labels
        windows, _, dones, infos = venv.step(action.astype(np.float32))
        labels = next_labels(venv, dones, infos)
    return (time.process_time() - begin) / steps * 1e3


def main() -> None:
    import torch
    from stable_baselines3 import PPO

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a distill run folder (config.json, model.zip, checkpoints/)")
    parser.add_argument("--steps", type=int, default=2048)
    args = parser.parse_args()
    torch.set_num_threads(1)
    config = DistillConfig.load(args.run / "config.json", {})
    state = json.loads((args.run / "checkpoints" / "state.json").read_text())
    student_input = StudentInput.from_json(state["student_input"])
    venv = make_vec_env(config, student_input)
    student = ActorSnapshot(PPO.load(args.run / "model.zip", env=venv, device="cpu").policy, student_input)
    for _ in range(2):
        print({mode: round(ms_per_step(venv, student, mode, args.steps, 11), 3) for mode in MODES}, "ms of CPU a step")


if __name__ == "__main__":
    main()
