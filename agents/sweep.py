"""``bilateral-bench train-sweep``: configs x training seeds of SB3 runs, one after another or as Ray tasks.

    bilateral-bench train-sweep --configs ppo_active.yaml ppo_self.yaml --seeds 0 1 2
                                [--timesteps N] [--root runs] [--ray [ADDRESS]]

Each run is exactly the single-run command's ``train --config C --seed S --out ROOT/<C stem>_seed<S>``
(the folder ``train`` picks by default), with its checkpoints and records. Resumable like ``train``: a
run whose metadata.json records its whole budget is finished and skipped, one with a checkpoint resumes
from it, the others start. Without ``--ray`` the runs go one after another in this process (each run
already uses the machine: its config's ``n_envs`` env processes). With ``--ray`` each run is one Ray
task reserving ``n_envs`` CPUs; a task writes its run folder itself, so on a cluster ``--root`` must be
a filesystem that every node mounts at the same path (a run's checkpoints are what resuming needs).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from bilateral_env.config import ConfigError
from engine.atomic import check_output_dir
from engine.scaleout import LOCAL, add_ray_argument, run_tasks

from .config import AgentConfig
from .train import RunPaths, check_resumable, train


@dataclass(frozen=True)
class SweepRun:
    config_name: str   # as given: a path or a shipped config's bare name
    seed: int
    run_dir: str       # absolute: a Ray task may run in another working folder

    def command(self, config: AgentConfig) -> list[str]:
        return ["bilateral-bench", "train", "--config", self.config_name, "--seed", str(self.seed),
                "--timesteps", str(config.total_timesteps), "--out", self.run_dir]


def sweep_runs(config_names: Sequence[str], seeds: Sequence[int], root: Path,
               timesteps: int | None) -> dict[str, tuple[SweepRun, AgentConfig]]:
    """Every (config, seed) run, validated before any starts: run folder name -> (run, its config). A run
    folder that holds a run of another config (anything but total_timesteps differs) is refused, so that
    neither a skip nor a resume reuses it."""
    runs = {}
    budget = {} if timesteps is None else {"total_timesteps": timesteps}
    for name in config_names:
        for seed in seeds:
            config = AgentConfig.load(name, budget | {"seed": seed})   # validated as train --set validates
            folder = f"{Path(name).stem}_seed{seed}"
            if folder in runs:
                raise ConfigError(f"two runs would share the folder {folder}: configs with the same file name")
            run = SweepRun(name, seed, str((root / folder).resolve()))
            if RunPaths(Path(run.run_dir)).file("config.json").is_file():
                check_resumable(RunPaths(Path(run.run_dir)), config)   # a run of another config is refused
            runs[folder] = (run, config)
    return runs


def run_state(run_dir: Path, config: AgentConfig) -> str:
    """"finished" (its metadata.json records the whole budget), "resume" (a checkpoint) or "start"."""
    paths = RunPaths(run_dir)
    metadata = paths.file("metadata.json")
    if metadata.is_file() and json.loads(metadata.read_text()).get("timesteps", 0) >= config.total_timesteps:
        return "finished"
    return "resume" if paths.latest.is_file() else "start"


def train_one(run: SweepRun, config: AgentConfig) -> dict:
    """One run of the sweep (a Ray task or a loop step): trained, or resumed, to its budget."""
    resume = run_state(Path(run.run_dir), config) == "resume"
    summary = train(config, run.run_dir, resume=resume, command=run.command(config) + (["--resume"] * resume),
                    progress=False)
    return {k: summary[k] for k in ("run_dir", "timesteps", "steps_per_s", "train_wall_s")}


def train_sweep(config_names: Sequence[str], seeds: Sequence[int], root: str | Path = "runs",
                timesteps: int | None = None, ray: str | None = None, cpus: int = 2) -> dict[str, dict]:
    """Train every run of the sweep that is not finished; returns run folder -> summary (finished ones
    skipped: {"skipped": True})."""
    runs = sweep_runs(config_names, seeds, Path(root), timesteps)
    todo = {f: rc for f, rc in runs.items() if run_state(Path(rc[0].run_dir), rc[1]) != "finished"}
    results: dict[str, dict] = {f: {"skipped": True} for f in runs if f not in todo}

    def done(folder: str, summary: dict) -> None:
        results[folder] = summary
        print(f"{folder}: {summary['timesteps']} timesteps at {summary['steps_per_s']:.0f} steps/s", file=sys.stderr)

    if ray is None:
        for folder, (run, config) in todo.items():
            done(folder, train_one(run, config))
    else:
        n_envs = max((config.n_envs for _, config in todo.values()), default=1)
        if ray == LOCAL and n_envs > cpus:   # Ray would wait for ever for a task it can never place
            raise ConfigError(f"a run needs {n_envs} CPUs (n_envs) but the local Ray has --cpus {cpus}")
        run_tasks(train_one, todo, ray, cpus, done, cpus_per_task=n_envs)
    return results


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--configs", nargs="+", required=True,
                        help="agent configs: shipped names (ppo_active.yaml) or paths")
    parser.add_argument("--seeds", nargs="+", type=int, required=True, help="training seeds, e.g. 0 1 2")
    parser.add_argument("--timesteps", type=int, default=None, help="override every config's total_timesteps")
    parser.add_argument("--root", default="runs", help="the runs' parent folder (default runs/)")
    parser.add_argument("--cpus", type=int, default=2, help="CPUs of the local Ray started by --ray (default 2)")
    add_ray_argument(parser, cpus_flag="--cpus")


def main(args: argparse.Namespace) -> int:
    root = check_output_dir(args.root, "--root")
    print(json.dumps(train_sweep(args.configs, args.seeds, root, args.timesteps, args.ray, args.cpus), indent=2))
    return 0
