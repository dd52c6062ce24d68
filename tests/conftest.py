import os
from collections import defaultdict

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "osmesa")
os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

import bilateral_env  # noqa: E402,F401  (registers the env ids)

ALL_IDS = sorted(bilateral_env.ENV_IDS)


def pytest_configure(config):
    # bilateral_env's own filter (its __init__) is undone by pytest's per-test warning capture: v0, v1
    # and v2 are three patients, not old and new versions, so Gymnasium's "out of date" notice misleads.
    config.addinivalue_line("filterwarnings",
                            r"ignore:.*The environment Bilateral\S*-v[01] is out of date:DeprecationWarning")
PAPER_IDS = ["BilateralPassive-v0", "BilateralActive-v0", "BilateralSelfMimic-v0", "BilateralSelfCooperative-v0"]


@pytest.fixture(scope="module")
def frozen_configs_digest():
    """Each set of config files digested as first seen in the module: other work editing configs/ must not
    re-key the episodes between two evaluations of one test (a real change re-keys them, tested on a
    copy in test_experiment)."""
    from engine import keys

    real, frozen = keys.files_digest, {}

    def first_digest(paths):
        paths = tuple(sorted(paths))
        return frozen.setdefault(paths, real(paths))

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(keys, "files_digest", first_digest)
        yield


@pytest.fixture
def make_env():
    """Build envs by id or kwargs and close them after the test."""
    import gymnasium as gym

    made = []

    def _make(env_id="BilateralActive-v0", **kwargs):
        env = gym.make(env_id, **kwargs)
        made.append(env)
        return env

    yield _make
    for env in made:
        env.close()


def synthetic_episodes(rows):
    """Synthetic benchmark episodes: (family, policy, raw) per row, paired by seed within a policy."""
    import pandas as pd

    frame = pd.DataFrame(rows, columns=["family", "policy", "raw"])
    frame["seed"] = frame.groupby(["family", "policy"]).cumcount()
    frame[["env_id", "subject", "stage", "stopped"]] = ("E", "S8", 5, False)
    return frame


class ObservingPolicy:
    """A policy that keeps every observation it is asked about and answers with ``policy``'s action."""

    def __init__(self, policy):
        self.policy, self.observations = policy, []

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        self.observations.append(obs)
        return self.policy.predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)


class UniformRandomPolicy:
    """Actions drawn uniformly in [-1, 1] from its own seeded generator."""

    def __init__(self, seed: int):
        self.rng = np.random.default_rng(seed)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        from bilateral_env import layout

        return self.rng.uniform(-1, 1, layout.ACTION_SIZE).astype("float32"), state


def read_rrd(path) -> dict[str, dict[str, list]]:
    """entity -> column -> values of the temporal rows in sim_time order; static rows under 'static:'."""
    from rerun.chunk import RrdReader

    rows: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    for chunk in RrdReader(path).stream():
        table = chunk.to_record_batch().to_pydict()
        order = np.argsort(table["sim_time"], kind="stable") if "sim_time" in table else range(chunk.num_rows)
        prefix = "static:" if chunk.is_static else ""
        for column, values in table.items():
            if ":" in column and not column.startswith("rerun."):
                rows[chunk.entity_path.lstrip("/")][prefix + column] += [values[i] for i in order
                                                                          if values[i] is not None]
    return rows
