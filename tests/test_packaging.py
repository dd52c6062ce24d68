"""The package installs from a wheel and runs outside the checkout (issue 13).

The configs are package data found with importlib.resources, so nothing may depend on the checkout's
layout; the slow test builds the wheel from the working tree, installs it with its dependencies into a
fresh virtualenv outside the checkout and runs what a new user runs first.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from agents.config import AGENT_CONFIG_DIR, AgentConfig
from bilateral_env.config import CONFIG_DIR

ROOT = Path(__file__).resolve().parent.parent
# Each layer's configs, as paths in the wheel: the env's and the agents' own.
SHIPPED_YAML = sorted(p.relative_to(ROOT).as_posix() for folder in (CONFIG_DIR, AGENT_CONFIG_DIR)
                      for p in folder.rglob("*.yaml"))


def test_configs_are_inside_the_package():
    import agents
    import bilateral_env
    assert CONFIG_DIR.parent == Path(bilateral_env.__file__).parent
    assert AGENT_CONFIG_DIR.parent == Path(agents.__file__).parent
    assert {"bilateral_env/configs/exercises.yaml", "bilateral_env/configs/references.yaml",
            "agents/configs/ppo_active.yaml"} <= set(SHIPPED_YAML)


def test_agent_config_by_bare_name_from_any_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    by_name = AgentConfig.load("ppo_active.yaml")
    assert by_name == AgentConfig.load(AGENT_CONFIG_DIR / "ppo_active.yaml")
    (tmp_path / "mine.yaml").write_text((AGENT_CONFIG_DIR / "ppo_active.yaml").read_text()
                                        .replace("seed: 0", "seed: 7"))
    assert AgentConfig.load("mine.yaml").seed == 7            # a path in the current folder still wins
    with pytest.raises(FileNotFoundError, match="nope.yaml"):
        AgentConfig.load("nope.yaml")


def test_a_path_into_the_agents_configs_old_folder_still_finds_the_config():
    """The agents' configs moved from bilateral_env/configs/agents/ to agents/configs/ (their layer's)."""
    shipped = AgentConfig.load(AGENT_CONFIG_DIR / "ppo_active.yaml")
    assert AgentConfig.load("bilateral_env/configs/agents/ppo_active.yaml") == shipped
    assert AGENT_CONFIG_DIR.parent.name == "agents" and not (ROOT / "bilateral_env/configs/agents").exists()
    with pytest.raises(FileNotFoundError, match="elsewhere/ppo_active.yaml"):   # another folder is not the old one
        AgentConfig.load("elsewhere/ppo_active.yaml")


def _working_tree_copy(dest: Path) -> Path:
    """The tracked files as they are now (committed or not), without build outputs or the venv."""
    files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    for name in filter(None, files.decode().split("\0")):
        src = ROOT / name
        if src.is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / name)
    return dest


def _build_wheel(tmp_path: Path) -> Path:
    src = _working_tree_copy(tmp_path / "src")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
                    "-w", str(tmp_path / "dist"), str(src)], check=True, capture_output=True)
    (wheel,) = (tmp_path / "dist").glob("bilateral_rehab-*.whl")
    return wheel


@pytest.mark.slow
def test_wheel_installs_and_runs_outside_the_checkout(tmp_path):
    wheel = _build_wheel(tmp_path)
    with zipfile.ZipFile(wheel) as zf:
        assert set(SHIPPED_YAML) <= set(zf.namelist())

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    python = venv / "bin" / "python"
    subprocess.run([str(python), "-m", "pip", "install", "-q", str(wheel)], check=True, capture_output=True)

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["MUJOCO_GL"] = "osmesa"
    script = (
        "import gymnasium as gym, numpy as np, bilateral_env, benchmarks, controllers\n"
        "from bilateral_env.config import CONFIG_DIR\n"
        "assert 'site-packages' in str(CONFIG_DIR), CONFIG_DIR\n"
        "ids = [i for i, spec in gym.registry.items() if str(spec.entry_point).startswith('bilateral_env')]\n"
        "for i in ids:\n"
        "    e = gym.make(i); e.reset(seed=0); e.step(e.action_space.sample()); e.close()\n"
        "from controllers.baselines import FuzzyGainScheduler\n"
        "e = gym.make('BilateralActive-v1'); obs, _ = e.reset(seed=0); p = FuzzyGainScheduler(); n = 0\n"
        "while True:\n"
        "    obs, r, term, trunc, info = e.step(p.predict(obs)[0]); n += 1\n"
        "    if term or trunc: break\n"
        "print(len(ids), n, info['safety_stop'])\n"
    )
    run = subprocess.run([str(python), "-W", "ignore", "-c", script], cwd=elsewhere, env=env,
                         capture_output=True, text=True, timeout=900)
    assert run.returncode == 0, run.stderr[-3000:]
    n_ids, n_steps, stopped = run.stdout.split()
    registry = __import__("gymnasium").registry
    ours = [i for i, spec in registry.items() if str(spec.entry_point).startswith("bilateral_env")]
    assert int(n_ids) == len(ours) and any(i.startswith("Ipam") for i in ours)
    assert (int(n_steps), stopped) == (1040, "None")          # no watchdog stop (its reason, else None)

    cli = venv / "bin" / "bilateral-bench"
    run = subprocess.run([str(cli), "reproduce", "--quick", "--out", "r"], cwd=elsewhere, env=env,
                         capture_output=True, text=True, timeout=900)
    assert run.returncode == 0, run.stderr[-3000:]
    assert "within a factor 2" in run.stdout
    assert (elsewhere / "r" / "report" / "report.md").is_file()
