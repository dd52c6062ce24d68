"""``bilateral-bench distill``: a privileged teacher distilled into an observation-only student by DAgger.

    bilateral-bench distill --config distill_active.yaml [--out runs/NAME] [--resume] [--set KEY=VALUE ...]

The teacher-student method of legged locomotion (Lee et al. 2020; Miki et al. 2022): the teacher (the
benchmark's oracle, controllers/references.py) reads the patient's ground truth; the student reads only
the observation, over a window of past steps (engine/history.py: the gains it set itself left out, as
the learnability probe measured). The student learns the teacher's actions by DAgger (Ross, Gordon and
Bagnell 2011): iteration i runs the mixture "the teacher's action with probability beta_i, else the
student's" on the training population (agents/population.py), labels every observation visited with
the teacher's action, and fits the student to everything aggregated so far. Because the later data are
the student's own visits, it learns to recover from its own mistakes, which plain behaviour cloning
on the teacher's visits does not teach (Ross et al.'s compounding error).

Why a loop of our own, not the ``imitation`` library's DAgger: imitation 1.0.1 pins gymnasium~=0.29 and
stable-baselines3~=2.2.1, and this project needs gymnasium >= 1.0. The loop below is short: collect,
aggregate, fit (mean-squared error of the policy's mean action to the teacher's), on an SB3 PPO
``ActorCriticPolicy``, so that the student is a plain PPO model that PPO can fine-tune (issue 21, item 3).

The run directory holds ``model.zip`` (the student; ``engine.policies.load_policy`` loads it with its
window and normalisation, so ``evaluate``, ``compare``, ``benchmark`` and ``record`` run it),
``config.json``, ``curve.csv`` (per iteration: beta, steps, the student's error to the teacher on the
newly collected data before fitting and on all the data after, wall time), ``metadata.json`` (the
command, versions, throughput) and ``checkpoints/`` (``data_<i>.npz`` per iteration, the optimiser
state, ``state.json``). Every file is written atomically.

What ``--resume`` guarantees: iteration i's envs are seeded from (seed, i) alone, its mixture's draws
and the fit's minibatches too, and the optimiser's state is saved with the student after every
iteration; so a run resumed after iteration i does what the uninterrupted run does from there
(tests/test_distill.py holds the two students to equal actions). Only ``iterations`` and
``max_train_minutes`` may differ from the run's config, to extend it.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np

from bilateral_env.config import ConfigError, from_mapping, to_plain
from engine.agent_file import import_sb3, save_agent
from engine.atomic import atomic_path, atomic_write_bytes, check_output_dir
from engine.history import StudentInput

from . import train
from .config import DistillConfig

TEACHER_ACTION = "teacher_action"   # the info key of the teacher's action for the coming step
ERROR_SAMPLE = 8192              # windows of the aggregate the curve's error_all_after is estimated on
RAW_WARMUP_STEPS = 32            # per env, before the raw VecEnv's timed steps
THROUGHPUT_STREAM = 1_000_000   # the seed stream of the throughput measurement, apart from every iteration's
CURVE_FIELDS = ("iteration", "beta", "steps", "episodes", "error_new_before", "error_all_after", "samples",
                "collect_s", "fit_s", "collect_cpu_s", "fit_cpu_s", "elapsed_s")


# ------------------------------------------------------------------------------------- the student's env

class StudentEnv(gym.Wrapper):
    """The env as the student sees it: each observation is the raw window of :class:`StudentInput`
    (normalised only by the student). With a ``teacher`` (a privileged reference), each reset's and
    step's info also carries the teacher's action for the coming step (``info["teacher_action"]``),
    decided on the info of the step just simulated, as the benchmark's rollout lets the oracle decide."""

    def __init__(self, env: gym.Env, student_input: StudentInput, teacher: Any = None) -> None:
        super().__init__(env)
        self.student_input = student_input
        self.teacher = teacher
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (student_input.size,), np.float32)
        self.window = None

    def _label(self, obs: np.ndarray, info: dict[str, Any]) -> None:
        if self.teacher is not None:
            self.teacher.observe(info)
            info[TEACHER_ACTION] = self.teacher.predict(obs)[0]

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.window = self.student_input.start(obs)
        self._label(obs, info)
        return self.window.flat(), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.window.push(self.student_input.features(obs))
        self._label(obs, info)
        return self.window.flat(), reward, terminated, truncated, info


def make_vec_env(config: DistillConfig, student_input: StudentInput) -> Any:
    """``n_envs`` population envs in one process (DummyVecEnv), each with its own teacher."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    from engine.policies import load_policy

    from .population import PopulationEnv

    def make(rank: int):
        def _init() -> gym.Env:
            kwargs = {} if config.observation == "v1" else {"observation": config.observation}
            env: gym.Env = PopulationEnv(config.env_ids, config.population, env_kwargs=kwargs)
            if config.max_episode_steps is not None:
                env = gym.wrappers.TimeLimit(env, config.max_episode_steps)
            return StudentEnv(env, student_input, load_policy(config.teacher, config.family, config.patient))
        return _init

    return DummyVecEnv([make(rank) for rank in range(config.n_envs)])


def iteration_seed(seed: int, iteration: int) -> int:
    """The seed of iteration ``iteration``'s envs, mixture and minibatches: from (seed, iteration) alone."""
    return int(np.random.SeedSequence([seed, iteration]).generate_state(1)[0])


# ------------------------------------------------------------------------------------- DAgger

@dataclass
class Batch:
    windows: np.ndarray      # (steps, input size) raw windows, as the student's env returns them
    actions: np.ndarray      # (steps, ACTION_SIZE) the teacher's labels
    episodes: int            # episodes that ended within the iteration


def student_actions(policy: Any, student_input: StudentInput, windows: np.ndarray) -> np.ndarray:
    """The student's deterministic actions (its Gaussian's mean, clipped as the env requires)."""
    import torch

    with torch.no_grad():
        obs = torch.as_tensor(student_input.normalise(windows))
        mean = policy.get_distribution(obs).distribution.mean
    return np.clip(mean.numpy(), -1.0, 1.0)


class ActorSnapshot:
    """The student's deterministic action in NumPy, from a copy of its actor's weights, for the steps of
    one collection, where the weights do not move. The same map as ``student_actions`` (Linear layers
    and their activations, then the action head; float32 rounding apart) at about a fifth of its cost
    for one window (71 against 366 us of CPU a step, against the env's 2.1 ms): torch's per-call
    overhead, not the arithmetic, was 15 % of a collection step (issue 21, item 4)."""

    ACTIVATIONS = {"Tanh": np.tanh, "ReLU": lambda x: np.maximum(x, 0.0)}

    def __init__(self, policy: Any, student_input: StudentInput):
        self.student_input = student_input
        self.layers = [self._layer(m) for m in (*policy.mlp_extractor.policy_net, policy.action_net)]

    @classmethod
    def _layer(cls, module: Any):
        name = type(module).__name__
        if name == "Linear":
            weight, bias = module.weight.detach().numpy().T.copy(), module.bias.detach().numpy().copy()
            return lambda x: x @ weight + bias
        if name in cls.ACTIVATIONS:
            return cls.ACTIVATIONS[name]
        raise ValueError(f"the student's actor has a {name} layer; ActorSnapshot reads Linear, "
                         f"{', '.join(cls.ACTIVATIONS)}")

    def __call__(self, windows: np.ndarray) -> np.ndarray:
        x = self.student_input.normalise(windows)
        for layer in self.layers:
            x = layer(x)
        return np.clip(x, -1.0, 1.0)


def collect(venv: Any, policy: Any, student_input: StudentInput, steps: int, beta: float, seed: int) -> Batch:
    """One DAgger iteration's data: the mixture (teacher with probability ``beta`` per env and step) run
    for ``steps`` steps of all envs together from a reset seeded by ``seed``; every visit labelled."""
    student = ActorSnapshot(policy, student_input)
    rng = np.random.default_rng(seed)
    venv.seed(seed)
    windows = venv.reset()
    labels = np.stack([info[TEACHER_ACTION] for info in venv.reset_infos])
    out_windows, out_labels, episodes = [], [], 0
    for _ in range(steps // venv.num_envs):
        out_windows.append(windows)
        out_labels.append(labels)
        action = labels
        if beta < 1.0:
            use_teacher = rng.random(venv.num_envs) < beta
            if not use_teacher.all():
                action = np.where(use_teacher[:, None], labels, student(windows))
        windows, _, dones, infos = venv.step(action.astype(np.float32))
        labels = next_labels(venv, dones, infos)
        episodes += int(dones.sum())
    return Batch(np.concatenate(out_windows).astype(np.float32), np.concatenate(out_labels).astype(np.float32),
                 episodes)


def next_labels(venv: Any, dones: np.ndarray, infos: list[dict[str, Any]]) -> np.ndarray:
    """The teacher's actions for the coming step; after an episode's end the VecEnv has reset that env,
    and its label is the reset's."""
    return np.stack([(venv.reset_infos[i] if dones[i] else infos[i])[TEACHER_ACTION] for i in range(len(infos))])


def action_error(policy: Any, student_input: StudentInput, windows: np.ndarray, actions: np.ndarray,
                 at_most: int | None = None, seed: int = 0) -> float:
    """Mean squared error of the student's actions to the teacher's, per action value; over ``at_most``
    of the windows drawn without replacement by ``seed`` where there are more (an estimate whose cost
    does not grow with DAgger's aggregate)."""
    if at_most is not None and len(windows) > at_most:
        index = np.sort(np.random.default_rng(seed).choice(len(windows), at_most, replace=False))
        windows, actions = windows[index], actions[index]
    chunks = [student_actions(policy, student_input, windows[i:i + 4096]) for i in range(0, len(windows), 4096)]
    return float(np.mean((np.concatenate(chunks) - actions) ** 2))


def fit(policy: Any, optimizer: Any, student_input: StudentInput, windows: np.ndarray, actions: np.ndarray,
        epochs: int, batch_size: int, seed: int, max_updates: int | None = None) -> None:
    """Regress the policy's mean action onto the teacher's (mean squared error), ``epochs`` passes in
    minibatches drawn by ``seed``, at most ``max_updates`` of them; only the actor's weights move (the
    value head is left for fine-tuning)."""
    import torch

    generator = torch.Generator().manual_seed(seed)
    starts = [start for _ in range(epochs) for start in range(0, len(windows), batch_size)][:max_updates]
    for start in starts:
        if start == 0:   # a new epoch: a new order
            order = torch.randperm(len(windows), generator=generator)
        index = order[start:start + batch_size].numpy()
        # Each minibatch normalised as it is drawn (elementwise: the same numbers as normalising the whole
        # aggregate first, which with the fit capped cost more than the updates).
        mean = policy.get_distribution(torch.as_tensor(student_input.normalise(windows[index]))).distribution.mean
        loss = torch.mean((mean - torch.as_tensor(actions[index])) ** 2)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()


# ------------------------------------------------------------------------------------- the run

class RunPaths(train.RunPaths):
    """train's run folder, with DAgger's own checkpoint files under ``checkpoints/``."""

    def data(self, iteration: int) -> Path:
        return self.checkpoints / f"data_{iteration:03d}.npz"

    def optimizer(self, iterations_done: int) -> Path:
        return self.checkpoints / f"optimizer_{iterations_done:03d}.pt"

    @property
    def state(self) -> Path:
        return self.checkpoints / "state.json"


def new_model(config: DistillConfig, venv: Any) -> Any:
    sb3 = import_sb3()
    policy_kwargs = {"net_arch": {"pi": list(config.net_arch), "vf": list(config.net_arch)},
                     "log_std_init": config.log_std_init}
    return sb3.PPO("MlpPolicy", venv, policy_kwargs=policy_kwargs, seed=config.seed, device="cpu", verbose=0)


def save_student(model: Any, student_input: StudentInput, config: DistillConfig, path: Path) -> None:
    save_agent(model, path, "ppo", obs_norm=None, residual_scale=None, config=to_plain(config),
               student=student_input.to_json())


def save_checkpoint(paths: RunPaths, model: Any, optimizer: Any, student_input: StudentInput,
                    config: DistillConfig, state: dict[str, Any]) -> None:
    """The student (model.zip), then its optimiser, then state.json last: a run killed in between
    resumes from the previous state.json, whose files are still complete."""
    import torch

    save_student(model, student_input, config, paths.model)
    buffer = io.BytesIO()
    torch.save(optimizer.state_dict(), buffer)
    atomic_write_bytes(paths.optimizer(state["iterations_done"]), buffer.getvalue())
    train.write_json(paths.state, state)
    previous = paths.optimizer(state["iterations_done"] - 1)   # state.json no longer names it
    previous.unlink(missing_ok=True)


def check_resumable(paths: RunPaths, config: DistillConfig) -> None:
    # The run's config read back as a config, so that a key added since (with its default, e.g.
    # ``patient``, ``population.sensor_bias``) is what the run had, not a difference.
    path = paths.file("config.json")
    try:
        saved = to_plain(from_mapping(DistillConfig, json.loads(path.read_text()), "config.json"))
    except ConfigError as exc:
        raise ConfigError(f"--resume: the run's {path} is not a config of this version: {exc}") from exc
    now = to_plain(config)
    differ = sorted(k for k in now if k not in ("iterations", "max_train_minutes") and saved.get(k) != now[k])
    if differ:
        raise ConfigError(f"--resume: the config differs from the run's in {differ}")


def start(paths: RunPaths, config: DistillConfig, resume: bool) -> dict[str, Any] | None:
    """The saved state to resume from, or None for a new run; refuses what would mix two runs."""
    state_file = paths.state
    if not resume:
        if state_file.is_file():
            raise FileExistsError(f"{paths.root} already holds a distillation run; pass --resume or another --out")
        return None
    if not state_file.is_file():
        raise FileNotFoundError(f"--resume: no checkpoint in {paths.checkpoints}")
    check_resumable(paths, config)
    return json.loads(state_file.read_text())


def measure_raw_steps(venv: Any, steps: int, seed: int, student: ActorSnapshot | None = None) -> tuple[float, float]:
    """Steps/s of the VecEnv stepped without learning, per second of wall time and per second of this
    process's CPU time: by the teacher's labels alone, or with ``student`` by the student's actions (its
    inference included, as train.py's raw VecEnv is stepped by the trained policy). The envs run in this
    process (DummyVecEnv), so the CPU-time rate is the one the shared machine's load leaves alone."""
    if steps == 0:
        return float("nan"), float("nan")
    venv.seed(seed)
    windows = venv.reset()
    labels = np.stack([info[TEACHER_ACTION] for info in venv.reset_infos])
    for i in range(RAW_WARMUP_STEPS + max(steps // venv.num_envs, 1)):
        if i == RAW_WARMUP_STEPS:   # the steps before untimed: the first after a start load the compiled kernels
            begin, begin_cpu = time.perf_counter(), time.process_time()
        action = labels if student is None else student(windows)
        windows, _, dones, infos = venv.step(action.astype(np.float32))
        labels = next_labels(venv, dones, infos)
    done = max(steps // venv.num_envs, 1) * venv.num_envs
    return done / (time.perf_counter() - begin), done / (time.process_time() - begin_cpu)


class Distilled(NamedTuple):
    summary: dict[str, Any]       # metadata.json's record
    model: Any                    # the student, an SB3 PPO model on the student's input
    student_input: StudentInput   # its window and normalisation


def distill(config: DistillConfig, run_dir: str | Path, resume: bool = False, command: list[str] | None = None,
            log: Any = None) -> Distilled:
    """Run (or resume) DAgger to ``config.iterations`` or ``max_train_minutes``. Throughput: steps/s over
    the iterations' collection and fitting beside the same VecEnv stepped by the teacher alone
    (``throughput_steps``), measured before the first iteration and after the last of each invocation."""
    import torch

    torch.set_num_threads(config.torch_threads)
    paths = RunPaths(Path(run_dir))
    state = start(paths, config, resume)
    student_input = StudentInput(config.observation, config.frames, config.keep_gains)
    venv = make_vec_env(config, student_input)
    sb3 = import_sb3()
    if state is None:
        train.write_json(paths.file("config.json"), to_plain(config))
        model = new_model(config, venv)
        raw, raw_cpu = measure_raw_steps(venv, config.throughput_steps, iteration_seed(config.seed, THROUGHPUT_STREAM))
        state = {"iterations_done": 0, "elapsed_s": 0.0, "curve": [], "steps": 0, "raw_steps_per_s": [raw],
                 "raw_cpu_steps_per_s": [raw_cpu]}
    else:
        student_input = StudentInput.from_json(state["student_input"])   # the envs' window is the same
        model = sb3.PPO.load(paths.model, env=venv, device="cpu")
    optimizer = torch.optim.Adam(model.policy.parameters(), lr=config.learning_rate)
    if state["iterations_done"]:
        optimizer.load_state_dict(torch.load(paths.optimizer(state["iterations_done"])))
    windows, actions = load_data(paths, state["iterations_done"])
    began = time.perf_counter() - state["elapsed_s"]
    stopped_by = "iterations"
    for i in range(state["iterations_done"], config.iterations):
        if time.perf_counter() - began > 60.0 * config.max_train_minutes:
            stopped_by = "max_train_minutes"
            break
        row, windows, actions = iteration(config, paths, model, optimizer, student_input, i, windows, actions)
        state["steps"] += row["steps"]
        row["elapsed_s"] = time.perf_counter() - began
        state.update(iterations_done=i + 1, elapsed_s=row["elapsed_s"], student_input=student_input.to_json())
        state["curve"].append(row)
        save_checkpoint(paths, model, optimizer, student_input, config, state)
        write_curve(paths, state["curve"])
        if log is not None:
            print(json.dumps(row), file=log)
    # Measured again at the end: the machine's load drifts over a run (its cores are shared), and the
    # ratio is taken to the mean of the two.
    raw, raw_cpu = measure_raw_steps(venv, config.throughput_steps, iteration_seed(config.seed, THROUGHPUT_STREAM + 1))
    state["raw_steps_per_s"].append(raw)
    state.setdefault("raw_cpu_steps_per_s", []).append(raw_cpu)   # a run started before it was measured lacks it
    if state["curve"]:
        state["student_stepped_cpu_steps_per_s"] = measure_raw_steps(
            venv, config.throughput_steps, iteration_seed(config.seed, THROUGHPUT_STREAM + 2),
            ActorSnapshot(model.policy, student_input))[1]
    venv.close()
    summary = run_summary(config, state, stopped_by, command)
    train.write_json(paths.file("metadata.json"), summary)
    return Distilled(summary, model, student_input)


def iteration(config: DistillConfig, paths: RunPaths, model: Any, optimizer: Any, student_input: StudentInput,
              i: int, windows: np.ndarray | None, actions: np.ndarray | None) -> tuple[dict[str, Any], np.ndarray,
                                                                                      np.ndarray]:
    """Collect with the mixture, aggregate, fit; the curve's row and the aggregated data."""
    beta = config.beta_decay ** i
    seed = iteration_seed(config.seed, i)
    t0, c0 = time.perf_counter(), time.process_time()
    batch = collect(model.get_env(), model.policy, student_input, config.steps_per_iteration, beta, seed)
    with atomic_path(paths.data(i)) as tmp:
        np.savez(tmp, windows=batch.windows, actions=batch.actions, episodes=batch.episodes)
    if student_input.mean is None:   # fixed from the teacher's own visits (iteration 0) for the run
        student_input.fit_normalisation(batch.windows)
    error_new = action_error(model.policy, student_input, batch.windows, batch.actions)
    windows = batch.windows if windows is None else np.concatenate([windows, batch.windows])
    actions = batch.actions if actions is None else np.concatenate([actions, batch.actions])
    t1, c1 = time.perf_counter(), time.process_time()
    fit(model.policy, optimizer, student_input, windows, actions, config.epochs, config.batch_size, seed,
        config.max_updates_per_iteration)
    row = {"iteration": i, "beta": beta, "steps": len(batch.windows), "episodes": batch.episodes,
           "error_new_before": error_new,
           "error_all_after": action_error(model.policy, student_input, windows, actions, ERROR_SAMPLE, seed),
           "samples": len(windows), "collect_s": t1 - t0, "fit_s": time.perf_counter() - t1,
           "collect_cpu_s": c1 - c0, "fit_cpu_s": time.process_time() - c1}
    return row, windows, actions


def load_data(paths: RunPaths, iterations: int) -> tuple[np.ndarray | None, np.ndarray | None]:
    if iterations == 0:
        return None, None
    parts = [np.load(paths.data(i)) for i in range(iterations)]
    return np.concatenate([p["windows"] for p in parts]), np.concatenate([p["actions"] for p in parts])


def write_curve(paths: RunPaths, rows: list[dict[str, Any]]) -> None:
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=CURVE_FIELDS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_bytes(paths.file("curve.csv"), text.getvalue().encode())


def cpu_throughput(state: dict[str, Any]) -> dict[str, float]:
    """Steps per second of this process's CPU time over the iterations' collection and fitting, beside
    the raw VecEnv's (issue 21, item 4, on a clock the other processes' load leaves alone); empty where
    an iteration or a raw measurement has no CPU time (a run resumed from before it was recorded)."""
    curve, raw = state["curve"], state.get("raw_cpu_steps_per_s", [])
    if not curve or not raw or any("collect_cpu_s" not in r for r in curve):
        return {}
    per_cpu_s = state["steps"] / sum(r["collect_cpu_s"] + r["fit_cpu_s"] for r in curve)
    record = {"cpu_steps_per_s": per_cpu_s, "raw_vecenv_cpu_steps_per_s": float(np.mean(raw)),
              "cpu_ratio_to_raw": per_cpu_s / float(np.mean(raw))}
    student_stepped = state.get("student_stepped_cpu_steps_per_s")
    if student_stepped is not None:   # the trained student acting, nothing learnt: train.py's raw VecEnv
        record.update(student_stepped_cpu_steps_per_s=student_stepped,
                      cpu_ratio_to_student_stepped=per_cpu_s / student_stepped)
    return record


def run_summary(config: DistillConfig, state: dict[str, Any], stopped_by: str, command: list[str] | None) -> dict:
    curve = state["curve"]
    collect_s, fit_s = sum(r["collect_s"] for r in curve), sum(r["fit_s"] for r in curve)
    steps_per_s = state["steps"] / (collect_s + fit_s) if curve else float("nan")
    raw = float(np.mean(state["raw_steps_per_s"]))
    summary = train.metadata(config, command, state["elapsed_s"])   # the same record as train's runs
    summary.update(cpu_throughput(state))
    summary.update({"iterations": state["iterations_done"], "steps": state["steps"], "stopped_by": stopped_by,
                    "train_wall_s": state["elapsed_s"], "steps_per_s": steps_per_s,
                    "raw_vecenv_steps_per_s": raw, "raw_vecenv_measurements": state["raw_steps_per_s"],
                    "ratio_to_raw": steps_per_s / raw, "collect_s": collect_s, "fit_s": fit_s,
                    "final_error_all": curve[-1]["error_all_after"] if curve else None})
    return summary


# ------------------------------------------------------------------------------------- command line

def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", required=True, help="distillation config, e.g. distill_active.yaml")
    parser.add_argument("--out", default=None, help="run directory (default runs/<config>_seed<seed>)")
    parser.add_argument("--resume", action="store_true", help="continue from the run's last iteration")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="settings",
                        help="override a config key (iterations=20, population.stages=[5,6]); repeatable")


def main(args: argparse.Namespace) -> int:
    import shlex
    import sys

    overrides = dict(train._setting(text) for text in args.settings)
    config = DistillConfig.load(args.config, overrides)
    out = check_output_dir(args.out or Path("runs") / f"{Path(args.config).stem}_seed{config.seed}", "--out")
    command = ["bilateral-bench", "distill", "--config", str(args.config), "--out", str(out)]
    command += [a for s in args.settings for a in ("--set", s)] + (["--resume"] if args.resume else [])
    summary = distill(config, out, resume=args.resume, command=command, log=sys.stderr).summary
    keys = ("iterations", "steps", "stopped_by", "train_wall_s", "steps_per_s", "raw_vecenv_steps_per_s",
            "ratio_to_raw", "cpu_ratio_to_raw", "cpu_ratio_to_student_stepped", "final_error_all")
    print(json.dumps({k: summary.get(k) for k in keys}))
    print(f"reproduce: {shlex.join(command)}", file=sys.stderr)
    return 0
