"""The experiment engine (engine/experiment.py, engine/keys.py, engine/workers.py): resuming gives the
uninterrupted run's frame, a key covers exactly the files an episode reads, old stores stay readable."""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import signal
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

import bilateral_env.config
from engine import experiment, keys
from engine.workers import Workers

REPO = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class ToyEpisode:
    """An episode config of the engine's contract (env_id and policy name what it reads)."""

    env_id: str
    policy: str
    subject: str
    seed: int


TOY_DESIGN = [ToyEpisode("BilateralActive-v1", "fuzzy", subject, seed) for subject in ("S8", "S9") for seed in range(3)]


def toy_job(key: str, config: ToyEpisode) -> dict[str, bytes]:
    """A deterministic stand-in for an episode: its 'score' from its config alone."""
    value = 0.1 * config.seed - 0.01 * int(config.subject[1:])
    return {f"episodes/{key}.json": experiment.document_bytes(key, config, result={"score": value})}


def toy_row(key: str, config: ToyEpisode, document: dict) -> dict:
    return {"hash": key, **dataclasses.asdict(config), **document["result"]}


TOY = experiment.Experiment(toy_job, experiment.field_reader("result"), toy_row)


def interrupting(after: int):
    """toy_job, with a Ctrl-C arriving in place of the episode after ``after`` finished ones."""
    done = []

    def job(key, config):
        if len(done) == after:
            raise KeyboardInterrupt
        done.append(key)
        return toy_job(key, config)
    return job


# ------------------------------------------------------------------------------------- resuming

def test_a_resumed_run_gives_the_uninterrupted_runs_frame(tmp_path):
    whole = experiment.run_experiment(TOY, TOY_DESIGN, tmp_path / "whole", workers=1, progress=False)
    cut = dataclasses.replace(TOY, job=interrupting(after=2))
    with pytest.raises(experiment.Interrupted, match="2 of 6 episodes kept"):
        experiment.run_experiment(cut, TOY_DESIGN, tmp_path / "resumed", workers=1, progress=False)
    resumed = experiment.run_experiment(TOY, TOY_DESIGN, tmp_path / "resumed", workers=1, progress=False)
    assert (resumed.attrs["episodes_run"], resumed.attrs["episodes_reused"]) == (4, 2)
    assert resumed.equals(whole)
    assert list((tmp_path / "resumed").rglob("*.tmp*")) == []


def test_workers_map_in_the_jobs_order_in_process_and_in_a_pool():
    jobs = [(n,) for n in (5, 1, 4, 2, 3)]
    with Workers(1) as here, Workers(2) as pool:
        assert here.map(abs, jobs) == pool.map(abs, jobs) == [5, 1, 4, 2, 3]
        assert pool.map(divmod, [(7, 2), (9, 4)]) == [(3, 1), (2, 1)]   # the same warm pool, a second batch


ANOTHER_THREADS_CTRL_C = """
import signal, sys, threading, time
from engine.workers import Workers
sent = []
def send():   # SIGINT to this timer thread itself: the main thread is not woken by the kernel
    sent.append(time.monotonic())
    signal.pthread_kill(threading.get_ident(), signal.SIGINT)
with Workers(2) as pool:
    threading.Timer(3.0, send).start()
    try:
        pool.map(time.sleep, [(30.0,), (30.0,)])
    except KeyboardInterrupt:
        print(f"stopped {time.monotonic() - sent[0]:.2f} s after the signal")
        sys.exit(130)
"""


def test_a_ctrl_c_that_lands_on_another_thread_still_stops_the_pool_at_once():
    """The kernel may hand a process's SIGINT to any of its threads; Python runs the handler in the main
    thread only when that one wakes, so an untimed wait for the jobs sleeps through it. A timer thread
    sends SIGINT to itself while two jobs sleep 30 s: the pool stops within a few POLL_S, not at the
    jobs' end."""
    done = subprocess.run([sys.executable, "-c", ANOTHER_THREADS_CTRL_C], capture_output=True, text=True,
                          timeout=25, env={**os.environ, "PYTHONPATH": str(Path(__file__).parents[1])},
                          preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))   # as a terminal's
    assert done.returncode == 130, done.stderr
    seconds = float(done.stdout.split()[1])
    assert seconds < 3.0   # POLL_S is 0.2; the jobs would have taken 30 s


def test_a_store_under_the_old_keys_is_read_not_rerun(tmp_path):
    """A store written when every config file entered every key: its episodes keep their keys while no
    config file changed (what those keys hashed), so an old results folder regenerates without a rerun."""
    digest = keys.legacy_folder_digest()
    for config in TOY_DESIGN:
        experiment.store_files(tmp_path, toy_job(keys.legacy_key(config, digest), config))
    never = dataclasses.replace(TOY, job=interrupting(after=0))
    frame = experiment.run_experiment(never, TOY_DESIGN, tmp_path, workers=1, progress=False)
    assert frame.attrs["episodes_run"] == 0
    assert frame["hash"].tolist() == [keys.legacy_key(c, digest) for c in TOY_DESIGN]


def test_the_old_keys_digest_is_the_old_configs_folders(tmp_path):
    """The folder as it was before the agents' YAML moved to agents/configs/: the old keys' digest."""
    from agents.config import AGENT_CONFIG_DIR

    old = tmp_path / "configs"
    shutil.copytree(bilateral_env.config.CONFIG_DIR, old)
    shutil.copytree(AGENT_CONFIG_DIR, old / "agents")
    assert keys.legacy_folder_digest() == keys.folder_digest(old) != keys.folder_digest()


# ------------------------------------------------------------------------------------- keys

@pytest.fixture
def config_copy(tmp_path, monkeypatch):
    """The package's configs/ copied, and the keys reading the copy."""
    copy = tmp_path / "configs"
    shutil.copytree(bilateral_env.config.CONFIG_DIR, copy)
    (copy / "agents").mkdir(exist_ok=True)
    (copy / "agents" / "ppo_active.yaml").write_text("learning_rate: 0.0003\n")
    monkeypatch.setattr(keys, "CONFIG_DIR", copy)
    monkeypatch.setattr(bilateral_env.config, "CONFIG_DIR", copy)
    return copy


def key_of(env_id: str, policy: str) -> str:
    return keys.episode_key(ToyEpisode(env_id, policy, "S8", 0), keys.files_digest(keys.episode_files(env_id, policy)))


CASES = [("BilateralActive-v1", "fuzzy"), ("BilateralActive-v1", "limp"), ("BilateralActive-v1", "oracle"),
         ("BilateralActive-v2", "fuzzy")]


@pytest.mark.parametrize(("edited", "rekeyed"), [
    ("agents/ppo_active.yaml", set()),                  # an agent's training config: no episode reads it
    ("fuzzy.yaml", {CASES[0], CASES[3]}),               # fuzzy's episodes only
    ("references.yaml", {CASES[2]}),                    # the searched references: the oracle's v1 episodes
    ("score_v2.yaml", {CASES[3]}),                      # the spastic patient's score: its episodes only
    ("patient.yaml", set(CASES)),                       # the world: every episode
])
def test_a_key_changes_with_the_files_its_episode_reads_and_no_other(config_copy, edited, rekeyed):
    before = {case: key_of(*case) for case in CASES}
    with (config_copy / edited).open("a") as f:
        f.write("\n# edited\n")
    after = {case: key_of(*case) for case in CASES}
    assert {case for case in CASES if before[case] != after[case]} == rekeyed


TRACE = """
import builtins, io, json, pathlib, sys
read = set()
_open = builtins.open
def tracing_open(file, *args, **kwargs):
    if isinstance(file, (str, pathlib.Path)):
        read.add(str(pathlib.Path(file).resolve()))
    return _open(file, *args, **kwargs)
builtins.open = io.open = tracing_open
env_id, spec, family = sys.argv[1:4]
from bilateral_env import references_of
from bilateral_env.config import CONFIG_DIR
from engine.policies import load_policy
from engine.rollout import rollout_by_id
rollout_by_id(env_id, load_policy(spec, family or None, references_of(env_id)), 0, max_steps=3)
print(json.dumps(sorted(p for p in read if p.startswith(str(CONFIG_DIR.resolve())))))
"""


@pytest.mark.parametrize(("env_id", "policy", "family"), [
    ("BilateralActive-v1", "fuzzy", ""), ("BilateralPassive-v1", "oracle", "passive"),
    ("BilateralSelfMimic-v0", "limp", ""), ("BilateralSelfCooperative-v2", "fuzzy", ""),
])
def test_the_key_covers_every_config_file_an_episode_opens(env_id, policy, family):
    """A fresh interpreter (no config cached yet) traces the files the episode opens under configs/."""
    out = subprocess.run([sys.executable, "-c", TRACE, env_id, policy, family], cwd=REPO, capture_output=True,
                         text=True, check=True, env={**os.environ, "PYTHONPATH": str(REPO)})
    opened = set(json.loads(out.stdout.strip().splitlines()[-1]))
    declared = {str(p.resolve()) for p in keys.episode_files(env_id, policy)}
    assert opened and opened <= declared, sorted(opened - declared)
