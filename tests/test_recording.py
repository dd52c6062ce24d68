"""Rerun recordings and rgb_array frames (issue 6): what they hold, and that they change nothing."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import ObservingPolicy, UniformRandomPolicy, read_rrd

from bilateral_env import layout, metrics, score
from bilateral_env.physics import default_configs
from bilateral_env.recording import RerunRecorder
from controllers.registry import make_policy
from engine.rollout import rollout

N_STEPS = 25
SCALAR_ENTITIES = (
    ["errors/master", "errors/master_slave", "errors/deviation", "errors/intention", "reward/total",
     "safety/stopped"]
    + [f"reward/{term}" for term in score.TERMS]
    + [f"{kind}/{arm}" for kind in ("gains/B", "gains/K", "fuzzy_U/dB", "fuzzy_U/dK") for arm in layout.ROLES]
)
BODIES = [f"{role}_{part}" for role in layout.ROLES
          for part in ("base_link", "wrist_3_link", "handle", "arm_upper", "arm_lower", "arm_hand")]
PATHS = ["reference", "desired_master", "desired_slave", "master", "slave", "intended_master", "intended_slave"]


def record_episode(make_env, path, n_steps=N_STEPS, **env_kwargs):
    env = RerunRecorder(make_env("BilateralActive-v0", max_episode_steps=n_steps, **env_kwargs), path=path,
                        flush_every=10)
    episode = rollout(env, make_policy("fuzzy"), seed=0)
    env.close()
    return read_rrd(path), episode.infos, episode.actions


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    import gymnasium as gym

    return record_episode(gym.make, tmp_path_factory.mktemp("rrd") / "episode.rrd")


def test_recording_holds_the_scene_with_a_pose_per_step(recorded):
    rows, infos, _ = recorded
    assert len(infos) == N_STEPS
    for body in BODIES:
        assert len(rows[f"world/bodies/{body}"]["Transform3D:translation"]) == N_STEPS + 1, body  # reset too
    meshes = [e for e in rows if e.startswith("world/bodies/master_base_link/") and
              "static:Mesh3D:vertex_positions" in rows[e]]
    capsules = [e for e in rows if e.startswith("world/bodies/slave_arm_lower/") and
                "static:Capsules3D:lengths" in rows[e]]
    assert meshes and capsules
    handle_pose = np.array(rows["world/bodies/master_handle"]["Transform3D:translation"][-1])
    # The handle body's origin sits on the grip bar, a few centimetres from the grip site (the info's master).
    assert np.linalg.norm(handle_pose - infos[-1]["master"]) < 0.1


def test_recording_holds_paths_and_forces(recorded):
    rows, infos, _ = recorded
    for name in PATHS:
        heads = [strips[0] for strips in rows[f"world/paths/{name}"]["LineStrips3D:strips"]]  # one a row
        assert len(heads) == N_STEPS + 1, name
        assert [len(h) for h in heads[:3]] == [1, 2, 3], name  # each row: the path so far (first piece)
    final_master = np.array(rows["world/paths/master"]["LineStrips3D:strips"][-1][0][-1])
    np.testing.assert_allclose(final_master, infos[-1]["master"], atol=1e-6)
    pieces = [e for e in rows if e.startswith("world/paths/master/piece_")]
    assert len(pieces) == 3  # flushes after 10, 20 and 25 steps
    for arm in layout.ROLES:
        assert len(rows[f"world/forces/{arm}"]["Arrows3D:vectors"]) == N_STEPS


def test_recording_holds_a_scalar_sample_per_step(recorded):
    rows, infos, actions = recorded
    for entity in SCALAR_ENTITIES:
        assert len(rows[entity]["Scalars:scalars"]) == N_STEPS, entity
    master_err = np.ravel(rows["errors/master"]["Scalars:scalars"])
    expected = 1e3 * metrics.error_norms([i["desired"] for i in infos], [i["master"] for i in infos])
    np.testing.assert_allclose(master_err, expected, rtol=1e-12)
    np.testing.assert_allclose(rows["gains/B/slave"]["Scalars:scalars"], [i["damping"][1] for i in infos])
    np.testing.assert_allclose(rows["gains/K/master"]["Scalars:scalars"], [i["stiffness"][0] for i in infos])
    u_damping, _ = layout.gains_from_action(actions)
    np.testing.assert_allclose(rows["fuzzy_U/dB/master"]["Scalars:scalars"], u_damping[:, 0], rtol=1e-6)
    np.testing.assert_allclose(np.ravel(rows["reward/force"]["Scalars:scalars"]),
                               [i["reward_force"] for i in infos])
    events = [text for (text,) in rows["events"]["TextLog:text"]]
    assert events[0].startswith("episode 1 starts") and "truncated" in events[-1]


def test_a_safety_stop_is_logged_as_an_event(make_env, tmp_path):
    cfg = default_configs()
    # A 1 N force limit: the first push of the active patient trips the watchdog.
    strict = dataclasses.replace(cfg, safety=dataclasses.replace(cfg.safety, force_limit=1.0))
    rows, infos, _ = record_episode(make_env, tmp_path / "stop.rrd", n_steps=30, configs=strict)
    assert infos[-1]["safety_stop"] is not None and len(infos) < 30
    events = [text for (text,) in rows["events"]["TextLog:text"]]
    assert f"safety stop: {infos[-1]['safety_stop']}" in events
    assert np.ravel(rows["safety/stopped"]["Scalars:scalars"])[-1] == 1.0


def random_rollout(env, n_steps, render):
    observer = ObservingPolicy(UniformRandomPolicy(3))
    episode = rollout(env, observer, seed=7, max_steps=n_steps,
                      on_step=(lambda _k, _info: env.render()) if render else None)
    return (np.array(observer.observations), episode.rewards, np.array([i["master"] for i in episode.infos]))


def test_rendering_and_recording_change_nothing(make_env, tmp_path):
    plain = random_rollout(make_env("BilateralActive-v0"), 15, render=False)
    watched = random_rollout(RerunRecorder(make_env("BilateralActive-v0", render_mode="rgb_array"),
                                    path=tmp_path / "watched.rrd", flush_every=4), 15, render=True)
    for a, b in zip(plain, watched, strict=True):
        np.testing.assert_array_equal(a, b)
