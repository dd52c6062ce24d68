"""Learned gain schedulers: configs, the training population, training, checkpoints/resume, loading.

Tiny budgets (64-step rollouts on the 56 s abduction exercise); SB3's own tests are the pattern.
"""

import argparse
import dataclasses
import json
import time
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from conftest import ObservingPolicy

import bilateral_env
from agents.config import AGENT_CONFIG_DIR, AgentConfig
from agents.population import PopulationEnv, out_of_range_variants
from bilateral_env import PAPER_FAMILIES, layout
from bilateral_env.config import ConfigError, load_yaml
from bilateral_env.patient import PatientConfig
from engine.policies import load_policy

pytest.importorskip("stable_baselines3")

SHIPPED = sorted(p for p in AGENT_CONFIG_DIR.glob("*.yaml") if not p.name.startswith("distill_"))  # DistillConfig
BASE_PATIENT = PatientConfig.load()


def tiny_dict(**overrides):
    data = load_yaml(AGENT_CONFIG_DIR / "ppo_active.yaml")
    data.update({"env_ids": ["BilateralActiveAbduction-v0"], "total_timesteps": 128, "n_envs": 1,
                 "checkpoint_every": 64, "curve_every": 64, "torch_threads": 1})
    data["ppo"].update({"n_steps": 64, "batch_size": 32, "n_epochs": 2})
    data["evaluation"].update({"enabled": False, "subjects": ["S8"], "out_of_range": False, "max_steps": 20})
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(data.get(key), dict):
            data[key] = {**data[key], **value}
        else:
            data[key] = value
    return data


def tiny(**overrides):
    return AgentConfig.from_dict(tiny_dict(**overrides))


def run(config, out, **kwargs):
    from agents.train import train

    return train(config, out, progress=False, command=["test"], **kwargs)


def policy_params(model_path):
    from stable_baselines3 import PPO

    state = PPO.load(model_path, device="cpu").policy.state_dict()
    return {k: v.numpy().copy() for k, v in state.items()}


def heldout_obs(n=40, seed=5):
    """Real observations of a held-out patient under the fuzzy baseline."""
    from controllers.registry import make_policy
    from engine.rollout import rollout_by_id

    observer = ObservingPolicy(make_policy("fuzzy"))
    rollout_by_id("BilateralActiveAbduction-v0", observer, seed, max_steps=n, subject="S9", stage=5)
    return np.array(observer.observations)


# ------------------------------------------------------------------------------------ configs
@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_shipped_configs_cover_a_family_and_hold_out_s8_s10(path):
    config = AgentConfig.load(path)
    families = [*PAPER_FAMILIES.values(), *bilateral_env.FAMILIES.values(), *bilateral_env.SPASTIC_FAMILIES.values()]
    assert tuple(config.env_ids) in families   # v0, v1 or v2 ids: one family's
    assert set(config.evaluation.subjects) == {"S8", "S9", "S10"}
    assert set(config.population.subjects) == {f"S{i}" for i in range(1, 8)}
    assert config.checkpoint_every % config.rollout_steps == 0


def test_shipped_configs_cover_every_family():
    families = {tuple(AgentConfig.load(p).env_ids) for p in SHIPPED if p.name.startswith("ppo_")}
    assert families == set(PAPER_FAMILIES.values())


def test_training_takes_the_benchmarks_adaptive_ids_and_refuses_unknown_ones():
    """The benchmark scores the adaptive patient (v1): an agent must be trainable on it, as on v0."""
    assert AgentConfig.from_dict(tiny_dict(env_ids=["BilateralActiveAbduction-v1"])).env_ids == \
        ("BilateralActiveAbduction-v1",)
    with pytest.raises(ConfigError, match=r"unknown id\(s\) \['BilateralActive-v9'\].*BilateralActive-v1"):
        AgentConfig.from_dict(tiny_dict(env_ids=["BilateralActive-v9"]))


def test_unknown_algorithm_is_refused_naming_the_valid_ones():
    with pytest.raises(ConfigError, match=r"unknown algorithm 'td3'.*\['ppo', 'sac', 'recurrent_ppo'\]"):
        AgentConfig.from_dict(tiny_dict(algorithm="td3"))


@pytest.mark.parametrize("overrides, key", [({"learning_rat": 1e-3}, "learning_rat"),
                                            ({"ppo": {"n_step": 64}}, "n_step")])
def test_unknown_key_is_refused_naming_it(overrides, key):
    data = tiny_dict()
    if "ppo" in overrides:
        data["ppo"].update(overrides["ppo"])
    else:
        data.update(overrides)
    with pytest.raises(ConfigError, match=f"unknown key.*'{key}'"):
        AgentConfig.from_dict(data)


def test_heldout_subjects_may_not_be_trained_on():
    with pytest.raises(ConfigError, match=r"\['S8'\].*population"):
        tiny(population={"subjects": ["S1", "S8"]})


def test_checkpoint_must_fall_on_a_rollout_boundary():
    with pytest.raises(ConfigError, match="checkpoint_every \\(96\\).*multiple.*64"):
        tiny(checkpoint_every=96)


def test_algorithm_needs_its_section():
    with pytest.raises(ConfigError, match="'sac:' section"):
        tiny(algorithm="sac")


# ------------------------------------------------------------------------------------ population
def _patients(seed, n=4):
    env = PopulationEnv(["BilateralActiveAbduction-v0", "BilateralActive-v0"], tiny().population)
    out = [env.reset(seed=seed)]
    out += [env.reset() for _ in range(n - 1)]
    env.close()
    return out


def test_population_draws_within_ranges_and_is_deterministic():
    pop = tiny().population
    first, again, other = _patients(3), _patients(3), _patients(4)
    for (obs_a, info_a), (obs_b, info_b) in zip(first, again):
        assert info_a["patient"] == info_b["patient"]
        np.testing.assert_array_equal(obs_a, obs_b)
    assert [i["patient"] for _, i in first] != [i["patient"] for _, i in other]
    for _, info in first + other:
        p = info["patient"]
        assert p["subject"] in pop.subjects and p["stage"] in pop.stages
        assert pop.reaction_delay[0] <= p["reaction_delay"] <= pop.reaction_delay[1]
        scale = p["voluntary"]["max_force"] / BASE_PATIENT.voluntary.max_force
        assert pop.max_force_scale[0] <= scale <= pop.max_force_scale[1]
        noise = p["sensor"]["noise_std"] / BASE_PATIENT.sensor.noise_std
        assert pop.noise_std_scale[0] <= noise <= pop.noise_std_scale[1]


def test_population_env_uses_the_drawn_patient():
    env = PopulationEnv(["BilateralActiveAbduction-v0"], tiny().population)
    _, info = env.reset(seed=11)
    inner = env.unwrapped
    assert inner.options.subject == info["patient"]["subject"]
    assert inner.options.stage == info["patient"]["stage"]
    assert inner.patient_cfg.reaction_delay == info["patient"]["reaction_delay"]
    env.close()


def test_a_population_sensor_bias_is_drawn_per_axis_within_its_range_and_reaches_the_sensors():
    from agents.population import sample_patient

    pop = dataclasses.replace(tiny().population, sensor_bias=3.0)
    rng = np.random.default_rng(5)
    biases = np.array([sample_patient(pop, BASE_PATIENT, rng).patient["sensor"]["bias_offset"] for _ in range(50)])
    assert biases.shape == (50, 3) and np.all(np.abs(biases) <= 3.0) and np.all(biases.std(axis=0) > 1.0)
    env = PopulationEnv(["BilateralActive-v1"], pop)
    _, info = env.reset(seed=2)
    assert env.unwrapped.physics.sensors.cfg.bias_offset == tuple(info["patient"]["sensor"]["bias_offset"])
    env.close()


def test_without_a_sensor_bias_the_population_draws_no_more_than_before():
    """sensor_bias 0 (the default) draws nothing: the generator is where the three parameters leave it,
    so every config written before the field samples the same patients."""
    from agents.population import sample_patient

    pop = tiny().population
    assert pop.sensor_bias == 0.0
    rng, twin = np.random.default_rng(9), np.random.default_rng(9)
    variant = sample_patient(pop, BASE_PATIENT, rng)
    twin.integers(len(pop.subjects)), twin.integers(len(pop.stages))
    delay = twin.uniform(*pop.reaction_delay)
    twin.uniform(*pop.max_force_scale), twin.uniform(*pop.noise_std_scale)
    assert variant.patient["reaction_delay"] == delay and "bias_offset" not in variant.patient["sensor"]
    assert rng.bit_generator.state == twin.bit_generator.state


def test_out_of_range_variants_leave_exactly_one_training_range():
    pop = tiny().population
    variants = out_of_range_variants(pop, "S8", 6, BASE_PATIENT)
    assert len(variants) == 4 and len({v.name for v in variants}) == 4
    for v in variants:
        values = {"reaction_delay": v.patient["reaction_delay"],
                  "max_force_scale": v.patient["voluntary"]["max_force"] / BASE_PATIENT.voluntary.max_force,
                  "noise_std_scale": v.patient["sensor"]["noise_std"] / BASE_PATIENT.sensor.noise_std}
        outside = [k for k, x in values.items() if not getattr(pop, k)[0] <= x <= getattr(pop, k)[1]]
        assert len(outside) == 1, (v.name, values)
        gym.make("BilateralActiveAbduction-v0", **v.env_kwargs()).close()  # the env accepts it


# ------------------------------------------------------------------------------------ training
@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    summary = run(tiny(), out)
    return out, summary


def test_training_writes_a_complete_run(trained):
    out, summary = trained
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["timesteps"] == 128 and summary["timesteps"] == 128
    assert meta["steps_per_s"] > 0 and meta["seed"] == 0 and meta["command"] == "test"
    assert meta["config"]["ppo"]["n_steps"] == 64
    assert json.loads((out / "checkpoints" / "latest.json").read_text())["timesteps"] == 128
    assert sorted(p.name for p in (out / "checkpoints").iterdir() if p.is_dir()) == ["0000000064", "0000000128"]
    assert (out / "learning_curve.csv").read_text().startswith("timesteps,episodes,mean_score")
    assert any((out / "tb").rglob("events.out.tfevents.*"))


def test_loaded_policy_predicts_as_the_trained_model_with_its_normalisation(trained):
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    out, _ = trained
    obs = heldout_obs()
    policy = load_policy(out / "model.zip")
    model = PPO.load(out / "model.zip", device="cpu")
    venv = DummyVecEnv([lambda: gym.make("BilateralActiveAbduction-v0")])
    stats = VecNormalize.load(str(out / "vecnormalize.pkl"), venv)
    expected, _ = model.predict(stats.normalize_obs(obs.astype(np.float32)), deterministic=True)
    actions, state = policy.predict(obs)
    assert state is None and actions.dtype == np.float32 and actions.shape == (len(obs), layout.ACTION_SIZE)
    np.testing.assert_array_equal(actions, np.clip(expected, -1, 1))
    # One observation gives the batch's action, to float32 rounding (a batched matmul sums differently).
    np.testing.assert_allclose(policy.predict(obs[7])[0], actions[7], rtol=0, atol=1e-6)
    unnormalised, _ = model.predict(obs.astype(np.float32), deterministic=True)
    assert not np.allclose(np.clip(unnormalised, -1, 1), actions)  # the statistics do matter
    assert np.all(np.abs(actions) <= 1.0)


def test_same_seed_gives_the_same_first_update(tmp_path):
    config = tiny(total_timesteps=64, checkpoint_every=64)
    runs = {name: run(dataclasses.replace(config, seed=seed), tmp_path / name)
            for name, seed in (("a", 1), ("b", 1), ("c", 2))}
    a, b, c = (policy_params(Path(runs[n]["run_dir"]) / "model.zip") for n in "abc")
    initial = policy_params(Path(runs["a"]["run_dir"]) / "checkpoints" / "0000000064" / "model.zip")
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])
    assert any(not np.array_equal(a[k], c[k]) for k in a)
    assert all(np.array_equal(a[k], initial[k]) for k in a)  # the final model is the checkpoint's


@pytest.mark.slow
def test_resume_matches_an_uninterrupted_run(tmp_path):
    """Two SubprocVecEnv workers; interrupted at the 256-step boundary (mid-episode: 560 steps)."""
    config = tiny(total_timesteps=512, checkpoint_every=256, n_envs=2)
    run(config, tmp_path / "full")
    run(dataclasses.replace(config, total_timesteps=256), tmp_path / "part")
    resumed = run(config, tmp_path / "part", resume=True)
    assert resumed["resumed_from"] == 256 and resumed["timesteps"] == 512
    full, part = policy_params(tmp_path / "full" / "model.zip"), policy_params(tmp_path / "part" / "model.zip")
    for key in full:
        np.testing.assert_allclose(part[key], full[key], rtol=0, atol=1e-6)
    halfway = policy_params(tmp_path / "full" / "checkpoints" / "0000000256" / "model.zip")
    assert any(not np.allclose(halfway[k], full[k], atol=1e-6) for k in full)  # it trained after resuming
    norm = [json.loads(zipfile.ZipFile(tmp_path / r / "model.zip").read("bilateral_agent.json"))["obs_normalization"]
            for r in ("full", "part")]
    np.testing.assert_allclose(norm[0]["mean"], norm[1]["mean"], rtol=1e-12)


def test_resume_refuses_a_changed_config_and_a_missing_checkpoint(trained, tmp_path):
    out, _ = trained
    with pytest.raises(ConfigError, match=r"differs.*\['net_arch'\]"):
        run(tiny(net_arch=[32]), out, resume=True)
    with pytest.raises(FileExistsError, match="--resume"):
        run(tiny(), out)
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "config.json").write_text(json.dumps(json.loads((out / "config.json").read_text())))
    with pytest.raises(FileNotFoundError, match="no checkpoint"):
        run(tiny(), tmp_path / "empty", resume=True)


def test_cli_trains_and_evaluates_against_fuzzy_on_the_same_episodes(tmp_path):
    from agents.evaluation import heldout_episodes, rollout_spec
    from benchmarks.cli import main
    from controllers.registry import make_policy

    data = tiny_dict(total_timesteps=64, evaluation={"enabled": True, "max_steps": 15})
    (tmp_path / "c.yaml").write_text(json.dumps(data))  # JSON is YAML
    assert main(["train", "--config", str(tmp_path / "c.yaml"), "--out", str(tmp_path / "r"), "--seed", "3",
                 "--no-progress"]) == 0
    report = json.loads((tmp_path / "r" / "evaluation.json").read_text())
    meta = json.loads((tmp_path / "r" / "metadata.json").read_text())
    assert meta["command"].startswith("bilateral-bench train --config") and meta["seed"] == 3
    specs = heldout_episodes(AgentConfig.from_dict(data))
    assert [e["subject"] for e in report["heldout"]["episodes"]] == [s.variant.subject for s in specs] == ["S8"]
    fuzzy = [rollout_spec(make_policy("fuzzy"), s, 15).score for s in specs]
    learned = [rollout_spec(load_policy(tmp_path / "r" / "model.zip"), s, 15).score for s in specs]
    assert report["heldout"]["fuzzy"]["scores"] == pytest.approx(fuzzy, rel=1e-12)
    assert report["heldout"]["learned"]["scores"] == pytest.approx(learned, rel=1e-12)
    assert fuzzy[0] < 0   # minus a mean cost (configs/score.yaml)


# ------------------------------------------------------------------------------------ bad models
def test_missing_and_non_model_files_are_refused(tmp_path):
    with pytest.raises(FileNotFoundError):
        load_policy(tmp_path / "nope.zip")
    (tmp_path / "text.zip").write_text("not a model")
    with pytest.raises(ValueError, match="not a Stable-Baselines3 model"):
        load_policy(tmp_path / "text.zip")
    with zipfile.ZipFile(tmp_path / "other.zip", "w") as z:
        z.writestr("readme.txt", "hello")
    with pytest.raises(ValueError, match="not a Stable-Baselines3 model.*'data'"):
        load_policy(tmp_path / "other.zip")


def test_model_for_another_observation_layout_is_refused(tmp_path):
    from stable_baselines3 import PPO

    class SmallBox(gym.Env):
        observation_space = gym.spaces.Box(-1, 1, (7,), np.float32)
        action_space = gym.spaces.Box(-1, 1, (layout.ACTION_SIZE,), np.float32)

    PPO("MlpPolicy", SmallBox(), n_steps=8, batch_size=8, device="cpu").save(tmp_path / "small.zip")
    with pytest.raises(ValueError, match=r"another observation layout.*\(7,\).*\(45,\)"):
        load_policy(tmp_path / "small.zip")


def test_model_with_another_layout_fingerprint_is_refused(trained, tmp_path):
    out, _ = trained
    with zipfile.ZipFile(out / "model.zip") as src, zipfile.ZipFile(tmp_path / "old.zip", "w") as dst:
        for name in src.namelist():
            data = src.read(name)
            if name == "bilateral_agent.json":
                record = json.loads(data)
                record["layout"]["arm_fields"] = list(reversed(record["layout"]["arm_fields"]))
                data = json.dumps(record)
            dst.writestr(name, data)
    with pytest.raises(ValueError, match="another observation/action layout: arm_fields"):
        load_policy(tmp_path / "old.zip")


# ------------------------------------------------------------------------------------ residual, SAC
def test_residual_action_adds_a_bounded_correction_to_fuzzy():
    from engine.agent_file import residual_action

    fuzzy = np.array([0.8, -0.9, 0.0, 0.2], np.float32)
    correction = np.array([1.0, -1.0, 3.0, -0.4], np.float32)
    np.testing.assert_allclose(residual_action(fuzzy, correction, 0.5), [1.0, -1.0, 0.5, 0.0], atol=1e-7)


def test_residual_policy_is_fuzzy_plus_scaled_model_output(tmp_path):
    from controllers.registry import make_policy
    from engine.agent_file import residual_action

    run(tiny(total_timesteps=64, residual=True, residual_scale=0.3), tmp_path / "res")
    policy = load_policy(tmp_path / "res" / "model.zip")
    assert policy.residual_scale == 0.3
    obs = heldout_obs(10)
    correction, _ = policy.model.predict(policy.obs_norm.apply(obs.astype(np.float32)), deterministic=True)
    expected = residual_action(make_policy("fuzzy").predict(obs)[0], correction, 0.3)
    np.testing.assert_array_equal(policy.predict(obs)[0], expected)


def _tiny_sac(**overrides):
    sac = {"learning_rate": 3e-4, "buffer_size": 1000, "learning_starts": 32, "batch_size": 16, "tau": 0.01,
           "gamma": 0.98, "train_freq": 1, "gradient_steps": 1, "ent_coef_init": 0.1, "learn_ent_coef": True,
           "log_std_init": -1.0}
    return tiny(algorithm="sac", sac=sac, net_arch=[32, 32], **overrides)


def test_sac_trains_checkpoints_its_buffer_and_loads(tmp_path):
    run(_tiny_sac(total_timesteps=48, checkpoint_every=48), tmp_path / "sac")
    assert (tmp_path / "sac" / "checkpoints" / "0000000048" / "replay_buffer.pkl").is_file()
    actions, _ = load_policy(tmp_path / "sac" / "model.zip").predict(heldout_obs(5))
    assert actions.shape == (5, layout.ACTION_SIZE) and np.all(np.abs(actions) <= 1.0)


@pytest.mark.slow
def test_sac_resume_matches_an_uninterrupted_run(tmp_path):
    from stable_baselines3 import SAC

    config = _tiny_sac(total_timesteps=160, checkpoint_every=80)
    run(config, tmp_path / "full")
    run(dataclasses.replace(config, total_timesteps=80), tmp_path / "part")
    run(config, tmp_path / "part", resume=True)
    full, part = (SAC.load(tmp_path / r / "model.zip", device="cpu").policy.state_dict() for r in ("full", "part"))
    for key in full:
        np.testing.assert_allclose(part[key].numpy(), full[key].numpy(), rtol=0, atol=1e-6)


def test_saved_model_through_the_runner_gives_the_in_process_metrics(trained, tmp_path):
    """Issue 5: `evaluate --policy PATH.zip` scores a saved agent exactly as running it here does."""
    from benchmarks.episodes import run_episode
    from benchmarks.runner import Design, evaluate
    from bilateral_env.metrics import episode_metrics

    out, _ = trained
    design = Design(subjects=("S8",), protocols=("active",), exercises=("abduction",), seeds=(3,))
    frame = evaluate(str(out / "model.zip"), design, tmp_path / "eval", workers=1, progress=False)
    row = frame.iloc[0]
    record, _, scores = run_episode("BilateralActiveAbduction-v0", load_policy(out / "model.zip"), 3, subject="S8",
                                    stage=int(row["stage"]))
    direct = episode_metrics(record) | scores
    for name in ("score", "master_rms_mm", "ms_max_mm", "deviation_rms_mm", "force_master_mean_n"):
        assert row[name] == pytest.approx(direct[name], rel=1e-12), name


# ------------------------------------------------------------------------------------ what a new user trips over
def write_config(tmp_path, **overrides) -> Path:
    path = tmp_path / "c.yaml"
    path.write_text(json.dumps(tiny_dict(**overrides)))  # JSON is YAML
    return path


def train_cli(*argv) -> int:
    from benchmarks.cli import main

    return main(["train", *map(str, argv), "--no-progress"])


def one_line(capsys) -> str:
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    return err


@pytest.mark.parametrize(("section", "subjects"), [("population", ["S1", "S99"]), ("evaluation", ["S99"])])
def test_an_unknown_subject_is_refused_when_the_config_loads(section, subjects):
    with pytest.raises(ConfigError, match=rf"{section}.subjects: unknown subject\(s\) \['S99'\]"):
        tiny(**{section: {"subjects": subjects}})


def test_an_enabled_evaluation_needs_its_subjects():
    with pytest.raises(ConfigError, match="an enabled evaluation needs subjects, stages and seeds"):
        tiny(evaluation={"enabled": True, "subjects": []})


def test_cli_refuses_a_bad_evaluation_subject_before_training(tmp_path, capsys):
    config = write_config(tmp_path, evaluation={"enabled": True, "subjects": ["S99"]})
    start = time.perf_counter()
    assert train_cli("--config", config, "--out", tmp_path / "run") == 2
    assert time.perf_counter() - start < 15.0 and not (tmp_path / "run").exists()
    assert "bilateral-bench train: error: evaluation.subjects: unknown subject(s) ['S99']" in one_line(capsys)


def test_cli_refuses_an_existing_run_without_resume_and_leaves_it(trained, tmp_path, capsys):
    out, _ = trained
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*")}
    assert train_cli("--config", write_config(tmp_path), "--out", out) == 2
    assert f"error: {out} already holds a run; pass --resume or another --out" in one_line(capsys)
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*")} == before


def test_set_overrides_dotted_keys_and_values_read_as_yaml(tmp_path):
    from agents.train import add_arguments, overrides_from_args

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    args = parser.parse_args(["--config", "c.yaml", "--set", "ppo.n_epochs=5", "--set", "population.stages=[5, 6]",
                              "--set", "residual=true", "--seed", "3"])
    overrides = overrides_from_args(args)
    assert overrides == {"ppo.n_epochs": 5, "population.stages": [5, 6], "residual": True, "seed": 3}
    config = AgentConfig.load(write_config(tmp_path), overrides)
    assert (config.ppo.n_epochs, config.population.stages, config.residual, config.seed) == (5, (5, 6), True, 3)


@pytest.mark.parametrize(("argv", "named"), [
    (["--set", "ppo.n_epoch=5"], r"c.yaml.ppo: unknown key(s) ['n_epoch']"),
    (["--set", "totl_timesteps=64"], r"c.yaml: unknown key(s) ['totl_timesteps']"),
    (["--set", "ppo.gamma=2"], "c.yaml.ppo.gamma: 2.0 out of range, must be <= 1.0 (with the overrides ppo.gamma=2)"),
    (["--set", "seed=zero"], "c.yaml.seed: expected an integer, got 'zero'"),
    (["--set", "total_timesteps.x=1"], "override 'total_timesteps.x': total_timesteps is 128, not a section"),
    (["--set", "ppo.n_epochs"], "--set 'ppo.n_epochs': expected KEY=VALUE"),
    (["--set", "net_arch=[64"], "--set 'net_arch=[64': the value is not YAML"),
    (["--set", "seed=1", "--seed", "2"], "config key(s) ['seed'] set more than once"),
])
def test_cli_set_is_refused_as_the_file_would_be(argv, named, tmp_path, capsys):
    assert train_cli("--config", write_config(tmp_path), "--out", tmp_path / "run", *argv) == 2
    assert named in one_line(capsys)
    assert not (tmp_path / "run").exists()


def test_final_rows_add_the_last_partial_bin_and_leave_the_curve_as_it_was():
    from agents.callbacks import LearningCurve

    curve = LearningCurve(every=100)
    assert curve.final_rows(10) == []
    for score, t in ((1.0, 60), (3.0, 100), (5.0, 130)):
        curve.add_episode(score, 50)
        curve.maybe_row(t)
    rows = curve.final_rows(150)
    assert [(r["timesteps"], r["episodes"], r["mean_score"], r["source"]) for r in rows] == [
        (100, 2, 2.0, "training"), (150, 1, 5.0, "training")]
    assert len(curve.rows) == 1 and curve.pending == [(5.0, 50)]  # a resumed run still bins as the full one


def test_a_budget_below_one_curve_interval_writes_the_saved_agents_point(tmp_path):
    import csv

    from agents.population import PopulationEnv
    from agents.train import boundary_seed
    from engine.rollout import rollout

    config = tiny(total_timesteps=64, checkpoint_every=64, curve_every=10_000)
    run(config, tmp_path / "r")  # 64 steps: no training episode (560 steps) ends
    with (tmp_path / "r" / "learning_curve.csv").open() as f:
        [row] = list(csv.DictReader(f))
    assert (row["timesteps"], row["episodes"], row["source"]) == ("64", "1", "evaluation")
    assert float(row["mean_length"]) == config.evaluation.max_steps
    env = PopulationEnv(config.env_ids, config.population)
    episode = rollout(env, load_policy(tmp_path / "r" / "model.zip"), boundary_seed(config.seed, 64),
                      max_steps=config.evaluation.max_steps)
    assert float(row["mean_score"]) == pytest.approx(episode.score, rel=1e-12)


def test_held_out_evaluation_shows_its_progress_episode_by_episode(monkeypatch):
    from agents import evaluation
    from controllers.registry import make_policy

    bars = []

    class Bar:
        def __init__(self, total, **kwargs):
            self.total, self.n, self.kwargs = total, 0, kwargs
            bars.append(self)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def update(self, n=1):
            self.n += n

    monkeypatch.setattr("tqdm.auto.tqdm", Bar)
    config = tiny(evaluation={"enabled": True, "max_steps": 2, "out_of_range": True})
    evaluation.evaluate(make_policy("stiff"), config, progress=True)
    [bar] = bars
    episodes = len(evaluation.heldout_episodes(config)) + len(evaluation.out_of_range_episodes(config))
    assert bar.total == bar.n == 2 * episodes and bar.kwargs["disable"] is None  # learned and fuzzy each
