"""Scale-out on Ray (issue 13): Ray tasks give the process pool's episodes exactly, and resume.

One local Ray (2 CPUs on 127.0.0.1, no external cluster) serves the module; the xdist group keeps its
tests on one worker so that the suite starts one Ray, not one per worker.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np
import pytest

from benchmarks import benchmark as bench
from benchmarks import runner
from engine import scaleout
from engine.experiment import episode_json_path, run_stored

pytestmark = pytest.mark.xdist_group("ray")

TWO_EPISODES = runner.Design(subjects=("S1",), protocols=("self_mimic",), exercises=("square",), seeds=(0, 1))
MEASURED_ONLY = ["wall_s"]


@pytest.fixture(scope="module")
def local_ray():
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, _node_ip_address="127.0.0.1", include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


@pytest.fixture(scope="module")
def pool_and_ray(tmp_path_factory, local_ray, frozen_configs_digest):
    pool_dir, ray_dir = tmp_path_factory.mktemp("pool"), tmp_path_factory.mktemp("ray")
    pool = runner.evaluate("fuzzy", TWO_EPISODES, pool_dir, workers=2, progress=False)
    on_ray = runner.evaluate("fuzzy", TWO_EPISODES, ray_dir, workers=2, progress=False, ray="local")
    return (pool_dir, pool), (ray_dir, on_ray)


def test_ray_episodes_equal_the_process_pools(pool_and_ray):
    (pool_dir, pool), (ray_dir, on_ray) = pool_and_ray
    assert len(pool) == 2 and on_ray.attrs["episodes_run"] == 2
    assert on_ray.drop(columns=MEASURED_ONLY).equals(pool.drop(columns=MEASURED_ONLY))
    for key in pool["hash"]:
        a, b = runner.load_series(pool_dir, key), runner.load_series(ray_dir, key)
        assert a.keys() == b.keys()
        assert all(np.array_equal(a[name], b[name]) for name in a)


def test_interrupted_ray_run_reruns_only_what_is_missing(pool_and_ray):
    (_, pool), (ray_dir, _) = pool_and_ray
    lost = pool["hash"].iloc[1]
    episode_json_path(ray_dir, lost).unlink()       # as if interrupted before its done-mark
    again = runner.evaluate("fuzzy", TWO_EPISODES, ray_dir, workers=2, progress=False, ray="local")
    assert (again.attrs["episodes_run"], again.attrs["episodes_reused"]) == (1, 1)
    assert again.drop(columns=MEASURED_ONLY).equals(pool.drop(columns=MEASURED_ONLY))


def test_ray_benchmark_equals_the_process_pools(tmp_path, local_ray, frozen_configs_digest):
    design = dataclasses.replace(bench.QUICK, stages=(5,), seeds=(0, 1), max_steps=40)
    results = [bench.benchmark(["nominal"], ["self"], design, tmp_path / engine, workers=2, progress=False, ray=ray)
               for engine, ray in (("pool", None), ("ray", "local"))]
    pool, on_ray = (r.frame.drop(columns=[c for c in r.frame if c == "wall_s"]) for r in results)
    assert len(pool) == 2 and pool.equals(on_ray)


def test_a_failing_task_raises_in_the_driver_and_stores_nothing(tmp_path, local_ray, frozen_configs_digest):
    config = dataclasses.replace(runner.episode_configs("fuzzy", TWO_EPISODES)[0], env_id="BilateralNoSuch-v0")
    with pytest.raises(Exception, match="BilateralNoSuch"):
        run_stored(tmp_path, {"k": config}, runner.run_episode_files, workers=2, total=1, progress=False, ray="local",
                   read=runner.read_stored_episode)
    assert not (tmp_path / "episodes").exists()


def test_ray_flag_without_address_starts_a_local_ray_with_one_it_names_a_cluster():
    parser = argparse.ArgumentParser()
    scaleout.add_ray_argument(parser)
    assert parser.parse_args([]).ray is None                 # the process pool
    assert parser.parse_args(["--ray"]).ray == scaleout.LOCAL
    assert parser.parse_args(["--ray", "auto"]).ray == "auto"


def test_missing_ray_names_the_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(ImportError, match=r"pip install 'bilateral-rehab\[ray\]'"):
        scaleout.import_ray()


# ------------------------------------------------------------------------------- training sweeps

def _tiny_config_file(folder, n_envs=1, name="tiny_active.yaml"):
    import yaml

    from agents.config import AGENT_CONFIG_DIR
    from bilateral_env.config import load_yaml

    data = load_yaml(AGENT_CONFIG_DIR / "ppo_active.yaml")
    data.update({"env_ids": ["BilateralActiveAbduction-v0"], "total_timesteps": 64 * n_envs, "n_envs": n_envs,
                 "checkpoint_every": 64 * n_envs, "curve_every": 64 * n_envs, "torch_threads": 1})
    data["ppo"].update({"n_steps": 64, "batch_size": 32, "n_epochs": 1})
    data["evaluation"]["enabled"] = False
    path = folder / name
    path.write_text(yaml.safe_dump(data))
    return path


def test_train_sweep_on_ray_puts_each_run_where_train_does_and_resumes(tmp_path, local_ray):
    pytest.importorskip("stable_baselines3")
    from agents import sweep

    config = _tiny_config_file(tmp_path)
    results = sweep.train_sweep([str(config)], [0, 1], tmp_path / "runs", ray="local")
    assert sorted(results) == ["tiny_active_seed0", "tiny_active_seed1"]
    for folder, summary in results.items():
        run_dir = tmp_path / "runs" / folder
        assert summary["run_dir"] == str(run_dir.resolve()) and summary["timesteps"] == 64
        metadata = __import__("json").loads((run_dir / "metadata.json").read_text())
        assert metadata["seed"] == int(folder[-1]) and (run_dir / "model.zip").is_file()
    again = sweep.train_sweep([str(config)], [0, 1, 2], tmp_path / "runs", ray="local")
    assert again["tiny_active_seed0"] == again["tiny_active_seed1"] == {"skipped": True}
    assert again["tiny_active_seed2"]["timesteps"] == 64


def test_train_sweep_refuses_a_run_the_local_ray_cannot_place(tmp_path):
    from agents import sweep
    from bilateral_env.config import ConfigError

    config = _tiny_config_file(tmp_path, n_envs=4)
    with pytest.raises(ConfigError, match="needs 4 CPUs"):
        sweep.train_sweep([str(config)], [0], tmp_path / "runs", ray="local", cpus=2)
    assert not (tmp_path / "runs").exists()


def test_train_sweep_refuses_a_run_folder_of_another_config(tmp_path):
    """A finished run trained with other settings is neither skipped as done nor resumed: refused first."""
    import json

    from agents import sweep
    from bilateral_env.config import ConfigError, to_plain

    config = _tiny_config_file(tmp_path)
    run_dir = tmp_path / "runs" / "tiny_active_seed0"
    run_dir.mkdir(parents=True)
    other = sweep.AgentConfig.load(str(config), {"seed": 0, "ppo.learning_rate": 1e-3})
    assert other != sweep.AgentConfig.load(str(config), {"seed": 0})
    (run_dir / "config.json").write_text(json.dumps(to_plain(other)))
    (run_dir / "metadata.json").write_text('{"timesteps": 64}')
    with pytest.raises(ConfigError, match="ppo"):
        sweep.train_sweep([str(config)], [0], tmp_path / "runs")


def test_ray_flag_alone_starts_a_local_ray_for_the_run_and_shuts_it_down(tmp_path):
    """--ray without an address in a process with no Ray: evaluate starts one (--workers CPUs), runs on
    it, and leaves none running (a subprocess: this module's other tests share an initialised Ray)."""
    import subprocess
    import textwrap

    script = textwrap.dedent(f"""
        import ray
        from benchmarks import runner
        design = runner.Design(subjects=("S1",), protocols=("self_mimic",), exercises=("square",), seeds=(0,))
        assert not ray.is_initialized()
        frame = runner.evaluate("fuzzy", design, {str(tmp_path)!r}, workers=1, progress=False, ray="local")
        print(len(frame), frame.attrs["episodes_run"], ray.is_initialized())
    """)
    run = subprocess.run([sys.executable, "-W", "ignore", "-c", script], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.split() == ["1", "1", "False"]
