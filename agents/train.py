"""``bilateral-bench train``: train a learned gain scheduler with Stable-Baselines3 (PPO or SAC).

    bilateral-bench train --config agents/configs/ppo_active.yaml [--timesteps N] [--out runs/NAME]
                          [--resume] [--seed S] [--set KEY=VALUE ...]

Read top to bottom: the command line, the run directory, the vectorised training envs (a new patient of
the training population every episode, agents/population.py), the model, checkpoints, training, the
final evaluation on held-out subjects against the fuzzy baseline, and the records.

The run directory holds ``model.zip`` (the agent, with its VecNormalize statistics and layout record;
``engine.policies.load_policy`` loads it), ``vecnormalize.pkl``, ``checkpoints/``, ``tb/`` (TensorBoard),
``learning_curve.csv``, ``evaluation.json``, ``config.json`` and ``metadata.json``. Every file is written
to a temporary name and renamed, so a reader or a crash never leaves half a file. The learning curve
always has a last row at the final timestep: the training episodes since the last full bin, or, when no
training episode ended within the budget, one episode of the saved agent on a training patient
(``source`` says which).

The whole config, overrides included, is validated and the run directory checked before anything is
built: a bad subject or key costs nothing, not the training budget.

What ``--resume`` guarantees. Checkpoints are taken between an update and the next rollout, every
``checkpoint_every`` timesteps. At each such boundary, in every run, all envs start a new episode seeded
from (seed, timesteps) alone; an episode in progress there is cut (a time-limit truncation, bootstrapped
as such). A checkpoint holds the model with its optimiser state, the VecNormalize statistics, the SAC
replay buffer, the torch / numpy / python / action-space RNG states and the learning curve. So a run
resumed from a boundary checkpoint collects the same transitions and makes the same updates as the
uninterrupted run of the same config and seed: equal to floating-point noise on the same machine and
thread count (tests/test_agents.py holds it to 1e-6). The final checkpoint of a run whose budget is not
a multiple of ``checkpoint_every``, or one stopped by ``max_train_minutes`` (metadata.json then says
``stopped_by_wall_limit``), resumes correctly but is not a boundary of a longer run.
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import platform
import random
import shlex
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bilateral_env.config import ConfigError, to_plain
from engine.agent_file import INSTALL_HINT, ObsNormalization, algorithm_classes, import_sb3, save_agent
from engine.atomic import atomic_directory, atomic_write_bytes, check_output_dir

from .config import AgentConfig

KEEP_CHECKPOINTS = 2  # the newest two: an interruption while writing one leaves the previous intact


# ------------------------------------------------------------------------------------ command line
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", required=True,
                        help="agent config: a shipped name (ppo_active.yaml) or a path, e.g. "
                             "agents/configs/ppo_active.yaml")
    parser.add_argument("--timesteps", type=int, default=None, help="override total_timesteps")
    parser.add_argument("--out", default=None, help="run directory (default runs/<config>_seed<seed>)")
    parser.add_argument("--resume", action="store_true", help="continue from the run's last checkpoint")
    parser.add_argument("--seed", type=int, default=None, help="override the config's seed")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="settings",
                        help="override a config key, dotted within a section (ppo.n_epochs=5, "
                             "population.stages=[5,6]); the value is read as YAML; repeatable")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def main(args: argparse.Namespace) -> int:
    config = AgentConfig.load(args.config, overrides_from_args(args))
    out = check_output_dir(args.out or Path("runs") / f"{Path(args.config).stem}_seed{config.seed}", "--out")
    summary = train(config, out, resume=args.resume, command=command_line(args, out), progress=not args.no_progress)
    print(json.dumps({k: summary[k] for k in ("run_dir", "timesteps", "steps_per_s", "train_wall_s")}))
    if "evaluation" in summary:
        held = summary["evaluation"]["heldout"]
        print(f"held-out mean score: learned {held['learned']['mean_score']:.4f}, "
              f"fuzzy {held['fuzzy']['mean_score']:.4f}")
    return 0


def overrides_from_args(args: argparse.Namespace) -> dict[str, Any]:
    """--set KEY=VALUE (each value read as YAML), --timesteps and --seed as dotted-key overrides; a key
    given twice is an error, not the last one silently winning."""
    pairs = [_setting(text) for text in args.settings]
    pairs += [(key, value) for key, value in (("total_timesteps", args.timesteps), ("seed", args.seed))
              if value is not None]
    keys = [key for key, _ in pairs]
    twice = sorted({key for key in keys if keys.count(key) > 1})
    if twice:
        raise ConfigError(f"config key(s) {twice} set more than once (--set, --timesteps, --seed)")
    return dict(pairs)


def _setting(text: str) -> tuple[str, Any]:
    import yaml

    key, equals, value = text.partition("=")
    if not equals or not key.strip():
        raise ConfigError(f"--set {text!r}: expected KEY=VALUE, e.g. ppo.n_epochs=5")
    try:
        return key.strip(), yaml.safe_load(value)
    except yaml.YAMLError as exc:
        raise ConfigError(f"--set {text!r}: the value is not YAML ({' '.join(str(exc).split())})") from exc


def command_line(args: argparse.Namespace, out: Path) -> list[str]:
    """The command that reproduces this run (the run directory made explicit)."""
    argv = ["bilateral-bench", "train", "--config", str(args.config), "--out", str(out)]
    for flag, value in (("--timesteps", args.timesteps), ("--seed", args.seed)):
        argv += [flag, str(value)] if value is not None else []
    for setting in args.settings:
        argv += ["--set", setting]
    return argv + (["--resume"] if args.resume else [])


# ------------------------------------------------------------------------------------ run directory
@dataclass(frozen=True)
class RunPaths:
    root: Path

    @property
    def model(self) -> Path:
        return self.root / "model.zip"

    @property
    def checkpoints(self) -> Path:
        return self.root / "checkpoints"

    def checkpoint(self, timesteps: int) -> Path:
        return self.checkpoints / f"{timesteps:010d}"

    @property
    def latest(self) -> Path:
        return self.checkpoints / "latest.json"

    def file(self, name: str) -> Path:
        return self.root / name


def write_json(path: Path, data: Any) -> None:
    atomic_write_bytes(path, (json.dumps(data, indent=1, sort_keys=True) + "\n").encode())


def save_vec_normalize(venv: Any, path: Path) -> None:
    """The VecNormalize statistics as ``VecNormalize.save`` pickles them, written atomically."""
    atomic_write_bytes(path, pickle.dumps(venv))


# ------------------------------------------------------------------------------------ training envs
def make_env_fn(config: AgentConfig, worker: bool = False):
    """A picklable factory of one training env: population -> (residual) -> Monitor. ``worker``: it runs
    in a SubprocVecEnv process, which then ignores SIGINT: a terminal's Ctrl-C reaches the whole process
    group, and a worker killed by it would break the parent's close (as benchmarks/runner's workers)."""

    def _init():
        from stable_baselines3.common.monitor import Monitor

        if worker:
            signal.signal(signal.SIGINT, signal.SIG_IGN)

        from agents.residual import ResidualFuzzyEnv

        from .population import PopulationEnv

        if config.init_from is None:
            env = PopulationEnv(config.env_ids, config.population)
        else:   # the student's own input: its observation version, through its window
            from engine.agent_file import read_student
            from engine.history import StudentObservation

            student = read_student(config.init_from)
            env = StudentObservation(PopulationEnv(config.env_ids, config.population,
                                                   env_kwargs={"observation": student.observation}), student)
        if config.residual:
            env = ResidualFuzzyEnv(env, config.residual_scale)
        return Monitor(env)

    return _init


def make_vec_env(config: AgentConfig) -> Any:
    """n_envs workers (SubprocVecEnv, one process each: the physics is the bottleneck), or one
    in-process env (DummyVecEnv) when n_envs is 1."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    if config.n_envs == 1:
        return DummyVecEnv([make_env_fn(config)])
    return SubprocVecEnv([make_env_fn(config, worker=True) for _ in range(config.n_envs)])


def normalized(config: AgentConfig, venv: Any) -> Any:
    from stable_baselines3.common.vec_env import VecNormalize

    if not (config.normalize_obs or config.normalize_reward):
        return venv
    gamma = config.hyperparameters.gamma
    return VecNormalize(venv, norm_obs=config.normalize_obs, norm_reward=config.normalize_reward, gamma=gamma)


def boundary_seed(seed: int, timesteps: int) -> int:
    """The env seed at a checkpoint boundary: a function of the run's seed and the timestep alone."""
    return int(np.random.SeedSequence([seed, timesteps]).generate_state(1)[0])


def boundary_reset(model: Any, config: AgentConfig, timesteps: int) -> None:
    """Start every env on a new episode seeded from (seed, timesteps); tell the model."""
    venv = model.get_env()
    venv.seed(boundary_seed(config.seed, timesteps))
    model._last_obs = venv.reset()  # VecNormalize also zeroes its running returns here
    model._last_episode_starts = np.ones(venv.num_envs, dtype=bool)
    if model._vec_normalize_env is not None:  # off-policy stores unnormalised obs in the buffer
        model._last_original_obs = model._vec_normalize_env.get_original_obs()


# ------------------------------------------------------------------------------------ the model
def algorithm_class(config: AgentConfig) -> Any:
    return algorithm_classes()[config.algorithm]


def make_model(config: AgentConfig, venv: Any, tb_dir: Path) -> Any:
    common = {"env": venv, "seed": config.seed, "device": "cpu", "verbose": 0, "tensorboard_log": str(tb_dir)}
    if config.algorithm in ("ppo", "recurrent_ppo"):
        p = config.hyperparameters
        policy_kwargs = {"net_arch": list(config.net_arch), "log_std_init": p.log_std_init}
        if config.algorithm == "recurrent_ppo":
            policy_kwargs |= {"lstm_hidden_size": p.lstm_hidden_size, "n_lstm_layers": p.n_lstm_layers}
        model = algorithm_class(config)(
            "MlpPolicy" if config.algorithm == "ppo" else "MlpLstmPolicy", learning_rate=p.learning_rate,
            n_steps=p.n_steps, batch_size=p.batch_size, n_epochs=p.n_epochs, gamma=p.gamma,
            gae_lambda=p.gae_lambda, clip_range=p.clip_range, ent_coef=p.ent_coef, vf_coef=p.vf_coef,
            max_grad_norm=p.max_grad_norm, policy_kwargs=policy_kwargs, **common)
        if config.init_from is not None:
            start_from_student(model, config)
        return model
    s = config.sac
    return algorithm_class(config)(
        "MlpPolicy", learning_rate=s.learning_rate, buffer_size=s.buffer_size, learning_starts=s.learning_starts,
        batch_size=s.batch_size, tau=s.tau, gamma=s.gamma, train_freq=s.train_freq,
        gradient_steps=s.gradient_steps, ent_coef=f"auto_{s.ent_coef_init}" if s.learn_ent_coef else s.ent_coef_init,
        policy_kwargs={"net_arch": list(config.net_arch), "log_std_init": s.log_std_init}, **common)


def start_from_student(model: Any, config: AgentConfig) -> None:
    """Copy a distilled student's policy (actor, its log-std, and its untrained critic) into ``model``;
    ConfigError where the architectures differ (net_arch must be the student's)."""
    student = import_sb3().PPO.load(config.init_from, device="cpu")
    try:
        model.policy.load_state_dict(student.policy.state_dict())
    except RuntimeError as exc:
        raise ConfigError(f"init_from {config.init_from}: the student's network is not this config's net_arch "
                          f"{list(config.net_arch)}: {str(exc).splitlines()[0]}") from None


def save_model(model: Any, config: AgentConfig, path: Path) -> None:
    """The agent file: SB3 zip + layout record + observation statistics (engine/agent_file.py); a
    fine-tuned student keeps the student's window (its record's ``student``), so it loads and acts as the
    student."""
    student = None
    if config.init_from is not None:
        from engine.agent_file import read_student

        student = read_student(config.init_from).to_json()
    save_agent(model, path, config.algorithm, ObsNormalization.from_vec_normalize(model.get_vec_normalize_env()),
               config.residual_scale if config.residual else None, to_plain(config), student)


# ------------------------------------------------------------------------------------ checkpoints
def rng_state(model: Any) -> dict[str, Any]:
    import torch

    # SB3 draws PPO's minibatch order from numpy's legacy global generator, so that is what to save.
    return {"torch": torch.get_rng_state(), "numpy": np.random.get_state(),  # noqa: NPY002
            "python": random.getstate(),
            "action_space": model.action_space.np_random.bit_generator.state}


def set_rng_state(model: Any, state: dict[str, Any]) -> None:
    import torch

    torch.set_rng_state(state["torch"])
    np.random.set_state(state["numpy"])  # noqa: NPY002
    random.setstate(state["python"])
    model.action_space.np_random.bit_generator.state = state["action_space"]


def save_checkpoint(paths: RunPaths, model: Any, config: AgentConfig, curve: Any, timesteps: int,
                    elapsed_s: float) -> None:
    """Write into a temporary directory, rename it, then point latest.json at it."""
    paths.checkpoints.mkdir(parents=True, exist_ok=True)
    final = paths.checkpoint(timesteps)
    with atomic_directory(final) as tmp:
        save_model(model, config, tmp / "model.zip")
        if model.get_vec_normalize_env() is not None:
            save_vec_normalize(model.get_vec_normalize_env(), tmp / "vecnormalize.pkl")
        if config.algorithm == "sac":
            model.save_replay_buffer(tmp / "replay_buffer.pkl")
        atomic_write_bytes(tmp / "rng.pkl", pickle.dumps(rng_state(model)))
        write_json(tmp / "state.json", {"timesteps": timesteps, "elapsed_s": elapsed_s, "curve": curve.to_json()})
    write_json(paths.latest, {"timesteps": timesteps, "dir": final.name})
    complete = sorted(p for p in paths.checkpoints.iterdir() if p.is_dir() and not p.name.startswith("."))
    for old in complete[:-KEEP_CHECKPOINTS]:
        shutil.rmtree(old)


def load_checkpoint(paths: RunPaths, config: AgentConfig) -> tuple[Any, dict[str, Any]]:
    """The model (with its envs, statistics, buffer and RNG states) and state.json of the last checkpoint."""
    from stable_baselines3.common.vec_env import VecNormalize

    ckpt = paths.checkpoints / json.loads(paths.latest.read_text())["dir"]
    venv = make_vec_env(config)
    if (ckpt / "vecnormalize.pkl").is_file():
        venv = VecNormalize.load(str(ckpt / "vecnormalize.pkl"), venv)
    # force_reset=False: SB3 would otherwise reset the envs in learn(), one VecNormalize update more
    # than the uninterrupted run makes; the boundary reset at the first rollout starts the episodes.
    model = algorithm_class(config).load(ckpt / "model.zip", env=venv, device="cpu", force_reset=False,
                                         tensorboard_log=str(paths.file("tb")))
    if config.algorithm == "sac":
        model.load_replay_buffer(ckpt / "replay_buffer.pkl")
    with (ckpt / "rng.pkl").open("rb") as f:
        set_rng_state(model, pickle.load(f))  # after load: SB3's load re-seeds from the saved seed
    return model, json.loads((ckpt / "state.json").read_text())


def check_resumable(paths: RunPaths, config: AgentConfig) -> None:
    """The resumed run must be the same run: only total_timesteps may change (to extend it)."""
    saved = json.loads(paths.file("config.json").read_text())
    now = to_plain(config)
    differ = sorted(k for k in now if k != "total_timesteps" and saved.get(k) != now[k])
    if differ:
        raise ConfigError(f"--resume: the config differs from the run's in {differ}")


# ------------------------------------------------------------------------------------ training
def versions() -> dict[str, str]:
    import gymnasium
    import mujoco
    import stable_baselines3
    import torch

    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5,
                                cwd=Path(__file__).parent).stdout.strip()
    except OSError:
        commit = ""
    return {"python": platform.python_version(), "numpy": np.__version__, "torch": torch.__version__,
            "stable_baselines3": stable_baselines3.__version__, "gymnasium": gymnasium.__version__,
            "mujoco": mujoco.__version__, "git_commit": commit, "torch_threads": str(torch.get_num_threads())}


def check_run_dir(paths: RunPaths, config: AgentConfig, resume: bool) -> None:
    """Before any work: a new run needs a directory that holds none; --resume, one with a checkpoint of
    the same config."""
    if not resume:
        if paths.latest.is_file():
            raise FileExistsError(f"{paths.root} already holds a run; pass --resume or another --out")
        return
    if not paths.latest.is_file():
        raise FileNotFoundError(f"--resume: no checkpoint in {paths.checkpoints}")
    check_resumable(paths, config)


def start_or_resume(paths: RunPaths, config: AgentConfig, resume: bool) -> tuple[Any, Any, int, float]:
    """(model, learning curve, timesteps already trained, wall seconds already spent)."""
    from .callbacks import LearningCurve

    if resume:
        model, state = load_checkpoint(paths, config)
        return model, LearningCurve.from_json(state["curve"]), int(state["timesteps"]), float(state["elapsed_s"])
    paths.root.mkdir(parents=True, exist_ok=True)
    write_json(paths.file("config.json"), to_plain(config))
    model = make_model(config, normalized(config, make_vec_env(config)), paths.file("tb"))
    return model, LearningCurve(config.curve_every), 0, 0.0


def train(config: AgentConfig, run_dir: str | Path, resume: bool = False, command: list[str] | None = None,
          progress: bool = True) -> dict[str, Any]:
    """Train (or resume) one run; returns the summary also written to metadata.json."""
    paths = RunPaths(Path(run_dir))
    check_run_dir(paths, config, resume)
    try:
        import torch

        from .callbacks import BoundaryCallback, CriticWarmup, TqdmProgress, WallClockLimit, curve_csv
    except ImportError as exc:
        raise ImportError(INSTALL_HINT) from exc
    torch.set_num_threads(config.torch_threads)  # small MLPs: more threads only contend with the envs
    wall_start = time.perf_counter()
    model, curve, start_t, elapsed_before = start_or_resume(paths, config, resume)

    def save(t: int) -> None:
        save_checkpoint(paths, model, config, curve, t, elapsed_before + time.perf_counter() - wall_start)

    callbacks = [BoundaryCallback(config.checkpoint_every, curve, save, lambda t: boundary_reset(model, config, t),
                                  start_t, resumed=resume),
                 CriticWarmup(config.critic_warmup_steps),
                 TqdmProgress(config.total_timesteps, start_t, enabled=progress),
                 WallClockLimit(60.0 * config.max_train_minutes, elapsed_before)]
    learn_start = time.perf_counter()
    try:
        if start_t < config.total_timesteps:
            try:
                model.learn(config.total_timesteps - start_t, callback=callbacks, tb_log_name="run",
                            reset_num_timesteps=False)
            except KeyboardInterrupt:
                raise KeyboardInterrupt(f"{paths.root} keeps its last checkpoint, if one was reached; continue "
                                        "with --resume") from None
        learn_s = time.perf_counter() - learn_start
        save_model(model, config, paths.model)   # before the measurement: a failure there loses no training
        if model.get_vec_normalize_env() is not None:
            save_vec_normalize(model.get_vec_normalize_env(), paths.file("vecnormalize.pkl"))
        raw_rate = raw_vecenv_rate(model, config)
    finally:
        model.get_env().close()
    curve_rows = curve.final_rows(model.num_timesteps) or [evaluated_curve_row(paths, config, model.num_timesteps)]
    atomic_write_bytes(paths.file("learning_curve.csv"), curve_csv(curve_rows).encode())
    summary = {"run_dir": str(paths.root), "timesteps": int(model.num_timesteps),
               "resumed_from": start_t if resume else None,
               "train_wall_s": learn_s, "steps_per_s": (model.num_timesteps - start_t) / max(learn_s, 1e-9),
               "stopped_by_wall_limit": callbacks[-1].stopped, "raw_vecenv_steps_per_s": raw_rate}
    summary["ratio_to_raw"] = None if raw_rate is None else summary["steps_per_s"] / raw_rate
    if config.evaluation.enabled:
        summary["evaluation"] = final_evaluation(paths, config, progress)
    summary.update(metadata(config, command, elapsed_before + time.perf_counter() - wall_start))
    write_json(paths.file("metadata.json"), summary)
    return summary


THROUGHPUT_SEED = 1_000_000   # the throughput measurement's env seed, apart from every boundary's


def raw_vecenv_rate(model: Any, config: AgentConfig) -> float | None:
    """Steps/s of a fresh VecEnv of the training's kind (so the training's statistics and RNGs stay as they
    are) stepped ``config.throughput_steps`` steps by the trained policy's stochastic actions, without
    learning: issue 21's denominator of the training's steps/s. None when not measured."""
    from stable_baselines3.common.vec_env import VecNormalize

    if not config.throughput_steps:
        return None
    venv = normalized(config, make_vec_env(config))
    try:
        if isinstance(venv, VecNormalize):   # the trained statistics, frozen (a reward-only VecNormalize has
            venv.training = False            # no observation statistics: SB3 makes obs_rms only with norm_obs)
            if venv.norm_obs:
                venv.obs_rms = model.get_vec_normalize_env().obs_rms
        venv.seed(THROUGHPUT_SEED)
        obs = venv.reset()
        state, starts = None, np.ones(venv.num_envs, dtype=bool)
        n = max(config.throughput_steps // venv.num_envs, 1)
        begin = time.perf_counter()
        for _ in range(n):
            action, state = model.predict(obs, state=state, episode_start=starts, deterministic=False)
            obs, _, starts, _ = venv.step(action)
        return n * venv.num_envs / (time.perf_counter() - begin)
    finally:
        venv.close()


# ------------------------------------------------------------------------------------ evaluation, records
def evaluated_curve_row(paths: RunPaths, config: AgentConfig, timesteps: int) -> dict[str, Any]:
    """The learning curve's one point when no training episode ended within the budget: one episode of
    the saved agent on a patient of the training population, seeded from (seed, timesteps), cut at
    evaluation.max_steps like the held-out evaluation's (smoke tests; whole when null)."""
    from engine.policies import load_policy
    from engine.rollout import rollout

    from .callbacks import curve_row
    from .population import PopulationEnv

    env = PopulationEnv(config.env_ids, config.population)
    try:
        episode = rollout(env, load_policy(paths.model), boundary_seed(config.seed, timesteps),
                          max_steps=config.evaluation.max_steps)
    finally:
        env.close()
    return curve_row(timesteps, [(episode.score, episode.steps)], "evaluation")


def final_evaluation(paths: RunPaths, config: AgentConfig, progress: bool = False) -> dict[str, Any]:
    """The saved agent (loaded back, as the evaluation runner will) vs fuzzy on held-out episodes."""
    from engine.policies import load_policy

    from .evaluation import evaluate

    start = time.perf_counter()
    report = evaluate(load_policy(paths.model), config, progress)
    report["wall_s"] = time.perf_counter() - start
    write_json(paths.file("evaluation.json"), report)
    return report


def metadata(config: AgentConfig, command: list[str] | None, wall_s: float) -> dict[str, Any]:
    argv = command if command is not None else sys.argv
    return {"command": shlex.join(argv), "cwd": os.getcwd(), "seed": config.seed, "config": to_plain(config),
            "versions": versions(), "wall_s_total": wall_s, "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "machine": {"platform": platform.platform(), "cpus": os.cpu_count()}}
