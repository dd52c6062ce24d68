"""``bilateral-bench probe``: how much of the oracle's state an observation-only policy can know (issue 21, item 1).

    bilateral-bench probe --family active [--patient v2] [--windows 1 4 16] [--observations v1 v2] --out DIR
                          [--driver best_fixed] [--train-seeds 100 101] [--test-seeds 0 1] [--stages 5 6]

Learnability is measured before any training (docs/design.md, "The benchmark's objective"). A non-privileged
driver (the family's best fixed gains) runs the episodes; at every step the probe records the
observation and the state the oracle reads from the info (``oracle.observe(info); oracle.state``: one
state name per arm, master then slave, whatever states the oracle has). Classifiers then predict each
arm's state from the last 1, 4 or 16 observations (engine/history.py: the gain fields, the driver's
own action, left out; oldest first):

- a linear probe: multinomial logistic regression on standardised features (Alain & Bengio 2016's
  linear probes), the floor of what is plainly in the observation;
- gradient boosting (scikit-learn's HistGradientBoostingClassifier), what a nonlinear reader finds.

On the spastic patient (``--patient v2``, issue 20) the states are the v2 oracle's (its phase, or the
strongest of its continuous features above 0.2: spasm, reflex, end range, slack;
controllers.references.spastic_state, read from the info whatever the oracle's table), and since that
oracle acts on the features themselves, regressors of the same two kinds (ridge, gradient boosting)
also predict each feature, scored by held-out R^2; and, where the splits hold more than one stage,
classifiers of the same kinds predict the affected arm's Brunnstrom stage (which the v2 oracle may
read: its stage offsets), scored like the states.

Both are trained on the training patients (S1-S7) and scored on held-out patients (S8-S10) with
disjoint seeds: a seed draws the patient's intention schedule whatever the subject, so with shared
seeds the exercise's clock (``progress``) gives the schedule away. Scores: balanced accuracy (the mean
of the per-state recalls; chance is 1 / the number of states the arm shows) and each state's recall
with what it is mostly mistaken for. Classes are not reweighted (scikit-learn's defaults).

Outputs under ``--out``: ``episodes/<name>.npz`` (one per episode, written atomically, reused by a
rerun: the collection resumes), ``summary.json`` and ``report.md``.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bilateral_env import BRUNNSTROM_STAGES, HELD_OUT_SUBJECTS, PATIENT_FAMILIES, TRAINING_SUBJECTS, layout
from bilateral_env.config import UserError
from engine.atomic import atomic_path, atomic_write_bytes, check_output_dir
from engine.history import check_frames, observation_columns, observation_features, stack_windows

MODELS = ("linear", "boosting")
RANDOM_STATE = 0


@dataclass(frozen=True)
class Split:
    """The patients and seeds of one side of the probe; an episode per subject x stage x seed, the
    family's env ids alternating by seed as in the benchmark (even seeds the first id)."""

    subjects: tuple[str, ...]
    stages: tuple[int, ...]
    seeds: tuple[int, ...]


@dataclass(frozen=True)
class ProbeEpisode:
    family: str
    env_id: str
    subject: str
    stage: int
    seed: int
    driver: str
    observation: str
    max_steps: int | None

    @property
    def patient(self) -> str:
        """The env id's patient version (v1, v2): whose oracle labels the episode."""
        from bilateral_env import patient_of

        return patient_of(self.env_id)

    @property
    def name(self) -> str:
        cut = "" if self.max_steps is None else f"_n{self.max_steps}"
        return (f"{self.family}_{self.env_id}_{self.subject}_stage{self.stage}_seed{self.seed}_{self.driver}_"
                f"{self.observation}{cut}")   # the env id names the patient


def check_splits(train: Split, test: Split, allow_shared_seeds: bool = False) -> None:
    """ValueError where the splits share a subject, or a seed (unless ``allow_shared_seeds``, for the
    check that the clock gives a shared seed's schedule away), or hold a stage that is not Brunnstrom's."""
    for name, split in (("train", train), ("test", test)):
        if not (split.subjects and split.stages and split.seeds):
            raise ValueError(f"the {name} split needs subjects, stages and seeds")
        bad = [s for s in split.stages if s not in BRUNNSTROM_STAGES]
        if bad:
            raise ValueError(f"{name} stages {bad} are not Brunnstrom stages {BRUNNSTROM_STAGES}")
    shared_subjects = sorted(set(train.subjects) & set(test.subjects))
    if shared_subjects:
        raise ValueError(f"subjects {shared_subjects} are in both splits; held-out patients must not be trained on")
    shared_seeds = sorted(set(train.seeds) & set(test.seeds))
    if shared_seeds and not allow_shared_seeds:
        raise ValueError(f"seeds {shared_seeds} are in both splits: a seed draws the patient's schedule, "
                         "so the clock would give it away; keep the seeds apart")


def split_episodes(family: str, split: Split, driver: str, observation: str,
                   max_steps: int | None = None, patient: str = "v1") -> list[ProbeEpisode]:
    env_ids = PATIENT_FAMILIES[patient][family]
    return [ProbeEpisode(family, env_ids[seed % len(env_ids)], subject, stage, seed, driver, observation, max_steps)
            for subject in split.subjects for stage in split.stages for seed in split.seeds]


class StateReader:
    """The oracle's state per arm from each info: on the v1 patient the benchmark oracle's (its phase or
    spasm, PhaseOracle.state); on the v2 patient the v2 oracle's names and continuous features
    (controllers.references.spastic_state), which need no searched table."""

    def __init__(self, family: str, patient: str) -> None:
        from engine.policies import load_policy

        self.oracle = load_policy("oracle", family) if patient == "v1" else None
        self.states: list[list[str]] = []
        self.features: list[np.ndarray] = []
        self.stages: list[int] = []

    def read(self, info: dict[str, Any]) -> None:
        if self.oracle is not None:
            self.oracle.observe(info)
            self.states.append(list(self.oracle.state))
            return
        from controllers.references import spastic_state

        names, features = spastic_state(info)
        self.states.append(names)
        self.features.append(features)
        self.stages.append(int(info["stage"]))

    def record(self) -> dict[str, np.ndarray]:
        out = {"state": np.array(self.states, dtype=str)}
        if self.features:
            out["features"] = np.array(self.features, dtype=np.float32)
            out["stage"] = np.array(self.stages, dtype=np.int64)
        return out


# ------------------------------------------------------------------------------------- collection

def run_probe_episode(episode: ProbeEpisode) -> dict[str, np.ndarray]:
    """The episode's observations (T+1, obs size; the reset's first) and the oracle's state per arm at
    each of them (T+1, 2; on the v2 patient also its features, (T+1, 2, 4)), under the driver (a
    privileged driver, the oracle, observes as in a rollout)."""
    import gymnasium as gym

    from engine.policies import load_policy

    reader = StateReader(episode.family, episode.patient)
    driver = load_policy(episode.driver, episode.family, episode.patient)
    kwargs = {} if episode.observation == "v1" else {"observation": episode.observation}
    env = gym.make(episode.env_id, subject=episode.subject, stage=episode.stage, max_episode_steps=episode.max_steps,
                   **kwargs)
    observe = driver.observe if getattr(driver, "privileged", False) else None
    try:
        obs, info = env.reset(seed=episode.seed)
        observations, state, start = [], None, np.ones(1, dtype=bool)
        while True:
            reader.read(info)
            observations.append(obs)
            if observe is not None:
                observe(info)
            # Every version begins with v1's fields: a driver of v1 (every reference) reads those.
            driver_obs = obs[:layout.OBS_SIZE] if getattr(driver, "observation", "v1") == "v1" else obs
            action, state = driver.predict(driver_obs, state=state, episode_start=start, deterministic=True)
            start = np.zeros(1, dtype=bool)
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
    finally:
        env.close()
    # The state after the last step has no step to act on; it is recorded with its observation all the
    # same, as the oracle would read it.
    reader.read(info)
    observations.append(obs)
    return {"obs": np.array(observations, dtype=np.float32), **reader.record()}


def collect(episodes: Sequence[ProbeEpisode], out_dir: Path, log: Any = None) -> list[dict[str, np.ndarray]]:
    """Each episode's record, from ``out_dir/episodes/<name>.npz`` where a previous run left it,
    otherwise run and saved there (atomically: an interrupted collection resumes)."""
    records = []
    for episode in episodes:
        path = out_dir / "episodes" / f"{episode.name}.npz"
        if not path.is_file():
            start = time.perf_counter()
            record = run_probe_episode(episode)
            with atomic_path(path) as tmp:
                np.savez_compressed(tmp, **record)
            if log is not None:
                print(f"{episode.name}: {len(record['obs'])} steps, {time.perf_counter() - start:.1f} s", file=log)
        with np.load(path) as data:
            records.append({key: data[key] for key in data.files})
    return records


def design_matrix(records: Sequence[dict[str, np.ndarray]], observation: str, keep_gains: bool, frames: int) -> tuple[
        np.ndarray, np.ndarray]:
    """Features (rows of every episode's windows, :func:`engine.history.stack_windows`) and the states
    (rows, 2 arms); windows never reach across episodes."""
    features = [stack_windows(observation_features(r["obs"], observation, keep_gains), frames) for r in records]
    return np.concatenate(features), np.concatenate([r["state"] for r in records])


def stage_targets(records: Sequence[dict[str, np.ndarray]]) -> np.ndarray | None:
    """The affected arm's Brunnstrom stage at every row of :func:`design_matrix` (the v2 oracle reads it:
    controllers.references.ArmSchedule.stages); None for records without it (v1, or collected before)."""
    if not all("stage" in r for r in records):
        return None
    return np.concatenate([r["stage"] for r in records]).astype(str)


def feature_targets(records: Sequence[dict[str, np.ndarray]]) -> np.ndarray | None:
    """The v2 oracle's continuous features of every row of :func:`design_matrix` (rows, 2, 4); None for
    records without them (the v1 patient)."""
    if not all("features" in r for r in records):
        return None
    return np.concatenate([r["features"] for r in records])


# ------------------------------------------------------------------------------------- classifiers

def make_classifier(model: str):
    from sklearn.ensemble import HistGradientBoostingClassifier
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    if model == "linear":
        return make_pipeline(StandardScaler(), LogisticRegression(max_iter=2000))
    if model == "boosting":
        return HistGradientBoostingClassifier(random_state=RANDOM_STATE)
    raise ValueError(f"unknown probe model {model!r}; valid: {list(MODELS)}")


def state_scores(truth: np.ndarray, predicted: np.ndarray) -> dict[str, Any]:
    """Balanced accuracy over the states that ``truth`` holds, each state's recall and support, and what
    each state is most often mistaken for (None where it never is)."""
    states = sorted(set(truth.tolist()))
    per_state = {}
    for s in states:
        mask = truth == s
        wrong = predicted[mask & (predicted != s)]
        values, counts = np.unique(wrong, return_counts=True)
        per_state[s] = {"recall": float(np.mean(predicted[mask] == s)), "support": int(mask.sum()),
                        "mostly_read_as": str(values[np.argmax(counts)]) if len(values) else None}
    return {"balanced_accuracy": float(np.mean([v["recall"] for v in per_state.values()])),
            "chance": 1.0 / len(states), "states": per_state}


def make_regressor(model: str):
    from sklearn.ensemble import HistGradientBoostingRegressor
    from sklearn.linear_model import Ridge
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    if model == "linear":
        return make_pipeline(StandardScaler(), Ridge(alpha=1.0))
    if model == "boosting":
        return HistGradientBoostingRegressor(random_state=RANDOM_STATE)
    raise ValueError(f"unknown probe model {model!r}; valid: {list(MODELS)}")


def feature_scores(model: str, train: tuple[np.ndarray, np.ndarray], test: tuple[np.ndarray, np.ndarray],
                   arm: int) -> dict[str, Any]:
    """Per v2 state feature of arm ``arm``: the held-out R^2 of a regressor fitted on ``train``
    (observation windows, features (rows, 2, 4)), with the share of held-out steps where the feature names
    the state (above FEATURE_STATE_LEVEL). A feature constant on either split (at 0 where it never acts)
    has no R^2 (None): nothing to predict."""
    from sklearn.metrics import r2_score
    from threadpoolctl import threadpool_limits

    from controllers.references import FEATURE_STATE_LEVEL, FEATURES

    out = {}
    for i, name in enumerate(FEATURES):
        y_train, y_test = train[1][:, arm, i], test[1][:, arm, i]
        share = float(np.mean(y_test > FEATURE_STATE_LEVEL))
        if np.ptp(y_train) == 0 or np.ptp(y_test) == 0:
            out[name] = {"r2": None, "active_share": share}
            continue
        with threadpool_limits(1):
            predicted = make_regressor(model).fit(train[0], y_train).predict(test[0])
        out[name] = {"r2": float(r2_score(y_test, predicted)), "active_share": share}
    return out


def fit_and_score(model: str, train: tuple[np.ndarray, np.ndarray], test: tuple[np.ndarray, np.ndarray],
                  arm: int | None = None) -> dict[str, Any]:
    """One classifier of arm ``arm``'s state (or, with ``arm`` None, of a per-row label such as the
    stage), fitted on ``train`` and scored on ``test`` (features, labels)."""
    from threadpoolctl import threadpool_limits

    def labels(y: np.ndarray) -> np.ndarray:
        return y if arm is None else y[:, arm]

    with threadpool_limits(1):   # the machine's cores are shared: one thread, as the env runs
        classifier = make_classifier(model).fit(train[0], labels(train[1]))
        predicted = classifier.predict(test[0])
    return state_scores(labels(test[1]), np.asarray(predicted))


@dataclass(frozen=True)
class ProbeSettings:
    family: str
    windows: tuple[int, ...]
    observations: tuple[str, ...]
    driver: str
    train: Split
    test: Split
    max_steps: int | None = None
    keep_gains: bool = False
    allow_shared_seeds: bool = False
    models: tuple[str, ...] = MODELS
    patient: str = "v1"   # v2: the spastic patient, its oracle's states and continuous features


def validate(settings: ProbeSettings) -> None:
    """UserError naming the first wrong setting, before any episode runs."""
    try:
        if settings.patient not in PATIENT_FAMILIES:
            raise ValueError(f"unknown patient {settings.patient!r}; valid: {sorted(PATIENT_FAMILIES)}")
        families = PATIENT_FAMILIES[settings.patient]
        if settings.family not in families:
            raise ValueError(f"unknown family {settings.family!r}; valid: {list(families)}")
        check_frames(settings.windows)
        for version in settings.observations:
            layout.observation_layout(version)
        unknown = [m for m in settings.models if m not in MODELS]
        if unknown:
            raise ValueError(f"unknown probe model(s) {unknown}; valid: {list(MODELS)}")
        check_splits(settings.train, settings.test, settings.allow_shared_seeds)
        if settings.max_steps is not None and settings.max_steps < 1:
            raise ValueError(f"max_steps must be at least 1, got {settings.max_steps}")
        from engine.policies import load_policy

        load_policy(settings.driver, settings.family, settings.patient)
    except (ValueError, FileNotFoundError) as exc:
        raise UserError(str(exc)) from exc


def run_probe(settings: ProbeSettings, out_dir: Path, log: Any = None) -> dict[str, Any]:
    """Collect the episodes and score every observation version x window x model x arm (module docstring)."""
    validate(settings)
    results, regression, stages, single = {}, {}, {}, []
    for version in settings.observations:
        train, test = (collect(split_episodes(settings.family, split, settings.driver, version, settings.max_steps,
                                              settings.patient), out_dir, log)
                       for split in (settings.train, settings.test))
        targets_train, targets_test = feature_targets(train), feature_targets(test)
        stage_train, stage_test = stage_targets(train), stage_targets(test)
        if settings.patient != "v1" and (stage_train is None or stage_test is None) and log is not None:
            print(f"{version}: no stage probe: episodes in {out_dir / 'episodes'} were collected before the "
                  "stage was recorded; remove them to collect again", file=log)
        for frames in settings.windows:
            data_train = design_matrix(train, version, settings.keep_gains, frames)
            data_test = design_matrix(test, version, settings.keep_gains, frames)
            for model in settings.models:
                for arm, role in enumerate(layout.ROLES):
                    key = f"{version}/{frames}/{model}/{role}"
                    if targets_train is not None:
                        regression[key] = feature_scores(model, (data_train[0], targets_train),
                                                         (data_test[0], targets_test), arm)
                    if len(set(data_train[1][:, arm].tolist())) < 2:   # e.g. passive's master: always at rest
                        single.append(key)
                        continue
                    results[key] = fit_and_score(model, data_train, data_test, arm)
                if stage_train is not None and len(set(stage_train)) > 1:
                    stages[f"{version}/{frames}/{model}"] = fit_and_score(model, (data_train[0], stage_train),
                                                                          (data_test[0], stage_test))
    summary = {"settings": asdict(settings), "columns": {v: observation_columns(v, settings.keep_gains).tolist()
                                                         for v in settings.observations},
               "results": results}
    if regression:
        summary["regression"] = regression
    if stages:
        summary["stage"] = stages
    if single:
        summary["single_state"] = single
    return summary


# ------------------------------------------------------------------------------------- report

def report_markdown(summary: dict[str, Any]) -> str:
    s = summary["settings"]
    patient = s.get("patient", "v1")
    lines = [f"# Learnability probe: {s['family']} family" + (f", {patient} patient" if patient != "v1" else ""), "",
             f"Driver `{s['driver']}`; train {', '.join(s['train']['subjects'])} x stages {s['train']['stages']} "
             f"x seeds {s['train']['seeds']}; held out {', '.join(s['test']['subjects'])} x stages "
             f"{s['test']['stages']} x seeds {s['test']['seeds']}; gains "
             f"{'kept' if s['keep_gains'] else 'left out'}; max_steps {s['max_steps']}.", "",
             "Balanced accuracy on the held-out episodes (chance in brackets), then each state's recall "
             "(-> what it is mostly read as).", "",
             "| observation | window | model | arm | balanced accuracy | recall per state |",
             "|---|---|---|---|---|---|"]
    for key, r in summary["results"].items():
        version, frames, model, role = key.split("/")
        recalls = ", ".join(f"{state} {v['recall']:.2f}" + (f" (-> {v['mostly_read_as']})" if v['mostly_read_as']
                                                              and v['recall'] < 0.5 else "")
                            for state, v in r["states"].items())
        lines.append(f"| {version} | {frames} | {model} | {role} | {r['balanced_accuracy']:.3f} "
                     f"({r['chance']:.2f}) | {recalls} |")
    if summary.get("single_state"):
        lines += ["", "One state only in the training episodes (nothing to tell apart, no classifier): "
                  + ", ".join(f"`{key}`" for key in summary["single_state"]) + "."]
    lines += _gain_table(summary) + _regression_table(summary) + _stage_table(summary)
    return "\n".join(lines) + "\n"


def _stage_table(summary: dict[str, Any]) -> list[str]:
    """The v2 patient's Brunnstrom stage, which the v2 oracle may read: held-out balanced accuracy and
    each stage's recall, from the same windows."""
    if "stage" not in summary:
        return []
    lines = ["", "## The affected arm's Brunnstrom stage (the v2 oracle's stage offsets): held-out balanced "
             "accuracy (chance in brackets)", "",
             "| observation | window | model | balanced accuracy | recall per stage |", "|---|---|---|---|---|"]
    for key, r in summary["stage"].items():
        recalls = ", ".join(f"{stage} {v['recall']:.2f}" for stage, v in r["states"].items())
        lines.append("| " + " | ".join(key.split("/")) + f" | {r['balanced_accuracy']:.3f} ({r['chance']:.2f}) | "
                     f"{recalls} |")
    return lines


def _regression_table(summary: dict[str, Any]) -> list[str]:
    """The v2 patient's continuous features: held-out R^2 per feature (the share of held-out steps where
    it names the state in brackets; '-' where it never varies)."""
    if "regression" not in summary:
        return []
    from controllers.references import FEATURES

    lines = ["", "## The v2 oracle's continuous features: held-out R^2 (share of steps where the feature names "
             "the state)", "", "| observation | window | model | arm | " + " | ".join(FEATURES) + " |",
             "|---|---|---|---|" + "---|" * len(FEATURES)]
    for key, per_feature in summary["regression"].items():
        cells = [("-" if v["r2"] is None else f"{v['r2']:.2f}") + f" ({v['active_share']:.2f})"
                 for v in (per_feature[f] for f in FEATURES)]
        lines.append("| " + " | ".join(key.split("/")) + " | " + " | ".join(cells) + " |")
    return lines


def _gain_table(summary: dict[str, Any]) -> list[str]:
    """Where two observation versions were probed: the second's gain over the first, per state."""
    versions = summary["settings"]["observations"]
    if len(versions) < 2:
        return []
    base, new = versions[0], versions[-1]
    lines = ["", f"## {new} against {base}: recall gained per state", "",
             "| window | model | arm | balanced accuracy | per state |", "|---|---|---|---|---|"]
    for key, r in summary["results"].items():
        version, frames, model, role = key.split("/")
        if version != base or f"{new}/{frames}/{model}/{role}" not in summary["results"]:
            continue
        other = summary["results"][f"{new}/{frames}/{model}/{role}"]
        per_state = ", ".join(f"{state} {other['states'][state]['recall'] - v['recall']:+.2f}"
                              for state, v in r["states"].items() if state in other["states"])
        lines.append(f"| {frames} | {model} | {role} | {r['balanced_accuracy']:.3f} -> "
                     f"{other['balanced_accuracy']:.3f} ({other['balanced_accuracy'] - r['balanced_accuracy']:+.3f}) | "
                     f"{per_state} |")
    return lines


# ------------------------------------------------------------------------------------- command line

def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--family", default="active", help=f"episode family, one of {list(PATIENT_FAMILIES['v1'])}")
    parser.add_argument("--patient", choices=sorted(PATIENT_FAMILIES), default="v1",
                        help="v1: the adaptive patient; v2: the spastic patient (issue 20), its oracle's states "
                             "and continuous features")
    parser.add_argument("--windows", type=int, nargs="+", default=[1, 4, 16], help="window lengths, steps")
    parser.add_argument("--observations", nargs="+", default=["v1"], help="observation versions (layout.py)")
    parser.add_argument("--driver", default="best_fixed", help="the policy that drives the episodes")
    parser.add_argument("--train-seeds", type=int, nargs="+", default=[100, 101])
    parser.add_argument("--test-seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--stages", type=int, nargs="+", default=[5, 6], help="Brunnstrom stages of both splits")
    parser.add_argument("--max-steps", type=int, default=None, help="cut episodes short (tests)")
    parser.add_argument("--keep-gains", action="store_true", help="keep the gain fields (a check, not a probe)")
    parser.add_argument("--allow-shared-seeds", action="store_true", help="let the splits share seeds (a check)")
    parser.add_argument("--out", required=True, help="output folder")


def main(args: argparse.Namespace) -> int:
    import sys

    out = check_output_dir(args.out, "--out")
    settings = ProbeSettings(args.family, tuple(args.windows), tuple(args.observations), args.driver,
                             Split(TRAINING_SUBJECTS, tuple(args.stages), tuple(args.train_seeds)),
                             Split(HELD_OUT_SUBJECTS, tuple(args.stages), tuple(args.test_seeds)),
                             args.max_steps, args.keep_gains, args.allow_shared_seeds, patient=args.patient)
    start = time.perf_counter()
    summary = run_probe(settings, out, log=sys.stderr)
    summary["wall_s"] = time.perf_counter() - start
    atomic_write_bytes(out / "summary.json", json.dumps(summary, indent=1).encode())
    atomic_write_bytes(out / "report.md", report_markdown(summary).encode())
    print(report_markdown(summary))
    return 0
