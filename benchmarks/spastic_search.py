"""``bilateral-bench search-references --patient v2``: the spastic patient's references, found by CMA-ES.

Issue 20's references a reviewer can trust: each is searched with a real optimiser (CMA-ES, Hansen's
``cma`` package) on the training population, with its budget and convergence recorded.

- ``best_fixed``: the best constant action with per-arm, per-axis gains (controllers.references
  ArmGroupConstant: master and slave; x, y and z, FAMILY_GROUPING; U_B and U_K, U_B alone in the self
  family, where K has no effect): the 12-value action.
- ``oracle``: per arm, gains per phase and axis group moved by a slope per continuous state feature of
  the spastic patient (PhaseStateOracle: spasm level, stretch reflex, end range, slacking) and, in self,
  by an offset per Brunnstrom stage (FAMILY_STAGES), started from the best fixed gains (so it can only
  match or beat them on the training episodes).
- ``--warm-start plane``: each kind started instead from the same kind's search of the first, plane
  grouping (x and y tied), its best point widened per axis (``widen``: the same actions), scored first
  and kept unless beaten; the two kinds are then independent and may run as two processes (``--kinds``).

Training episodes: subjects S1-S7 x stages 5-7 x TRAINING_SEEDS, the family's env ids alternating; the
benchmark holds out S8-S10 and draws its seeds from a stream no training default reaches. Each
generation of each search is checkpointed (the CMA state, pickled, written atomically), so an
interrupted search resumes where it stopped; the result goes to configs/references_v2.yaml.
"""

from __future__ import annotations

import dataclasses
import pickle
import subprocess
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from benchmarks.search_references import TrainingEpisode, design_episodes
from bilateral_env import SPASTIC_FAMILIES
from bilateral_env.layout import GAINS, ROLES
from controllers.references import AXIS_GROUPINGS, FEATURES, ORACLE_STAGES
from engine.atomic import atomic_write_bytes
from engine.workers import Workers

TRAINING_SUBJECTS = ("S1", "S2", "S3", "S4", "S5", "S6", "S7")
TRAINING_STAGES = (5, 6, 7)
TRAINING_SEEDS = (1000, 1001)
FAMILY_PHASES = {"passive": ("rest",), "active": ("rest", "move", "hold"), "self": ("move", "hold")}
FAMILY_GAINS = {"passive": GAINS, "active": GAINS, "self": ("damping",)}   # self: K has no effect
FAMILY_FEATURES = {"passive": ("spasm", "reflex", "end_range"), "active": FEATURES, "self": FEATURES}
# The slave's offset per Brunnstrom stage (PhaseStateOracle): in self the best constant slave differs by
# stage (damped at 5, where a tremulous, weak arm would drag the shared path, 000 eq. 7; the least damping
# at 7, where the arm helps drive it: scripts/state_headroom.py --by-stage). Passive and active were
# searched without (their feature slopes carry the state).
FAMILY_STAGES = {"passive": (), "active": (), "self": ORACLE_STAGES}
# The axis groups each family's references have (controllers.references.AXIS_GROUPINGS): x, y and z apart in
# every family, so that best_fixed is issue 20's "best constant 12-value action". The first searches tied x
# and y ("plane"), and check-best-fixed's per-axis probes beat their best constants on the held-out design:
# self's slave wants more damping along x and less along y (together +0.012 raw on 41 of 42 training and 85
# of 90 held-out episodes, half the tied oracle's held-out margin: docs/results/search_v2/pilots/
# per_axis_constant.py); passive's master wants more stiffness along x and y (+0.0096 raw on 42 of 42
# training episodes, inside the tied space: that search stopped short too) and more damping along y;
# active's master less damping along x (80 of 90). Their checkpoints are docs/results/search_v2/*_plane.pkl.
FAMILY_GROUPING = {"passive": "axis", "active": "axis", "self": "axis"}
# First steps at a bound. An entry the start holds at its bound (within BOUND_MARGIN) takes its first steps
# at BOUND_STEP of sigma0. CMA-ES repairs a step across the bound, so every step there moves the entry
# inward, and where the start sits at the bound because the optimum lies at or beyond it, each such step
# loses: in self the least damping wins for the master in every state (docs/results/search_v2/pilots/
# state_headroom_self_master.log), and at sigma0 0.3 with every entry alike the oracle's candidates drew the
# master's damping off its floor and lost to their start (5 generations, -0.856 to -0.905 against -0.820),
# as did the warm best_fixed's first generation (-0.857 against -0.820). With the master's entries at 1/6
# (MASTER_STEP until the seventh session, which named self's master; the entries at a bound in self's starts
# are exactly those) both searches rose from their starts. The warm passive and active starts hold entries at
# a bound too (passive best_fixed 3, oracle 2; active oracle 7; search_v2 README), so the rule is the bound's.
BOUND_STEP = 1 / 6
BOUND_MARGIN = 0.02
KINDS = ("best_fixed", "oracle")
SLOPE_BOUND = 2.0


def groups(family: str, grouping: str | None = None) -> tuple[str, ...]:
    """The axis group names of the family's grouping (or the one named), in the search vector's order."""
    return tuple(AXIS_GROUPINGS[grouping or FAMILY_GROUPING[family]])


def training_episodes(family: str) -> list[TrainingEpisode]:
    """Every training subject x stage x seed (42), the family's env ids alternating."""
    return design_episodes(SPASTIC_FAMILIES[family], TRAINING_SUBJECTS, TRAINING_STAGES, TRAINING_SEEDS)


# ----------------------------------------------------------------------------- the search space
def _group_gains(values: dict[str, float]) -> dict:
    return {"damping": values.get("damping", 0.0), "stiffness": values.get("stiffness", 0.0)}


def decode_best_fixed(family: str, x: Sequence[float], grouping: str | None = None) -> dict:
    """references_v2.yaml's best_fixed mapping from a search vector (ROLES x groups x the family's gains)."""
    gains = FAMILY_GAINS[family]
    it = iter(np.asarray(x, float).tolist())
    return {role: {group: _group_gains({g: next(it) for g in gains}) for group in groups(family, grouping)}
            for role in ROLES}


def decode_oracle(family: str, x: Sequence[float], grouping: str | None = None) -> dict:
    """references_v2.yaml's oracle mapping: per arm, phases x groups x gains; the slave also a slope per
    feature and gain (the unaffected arm has no spastic state) and, in FAMILY_STAGES' families, an offset
    per stage, group and gain."""
    n = dimension(family, "oracle", grouping)
    if len(x) != n:
        raise ValueError(f"the {family} oracle's vector has {n} entries, got {len(x)}")
    gains, it, names = FAMILY_GAINS[family], iter(np.asarray(x, float).tolist()), groups(family, grouping)
    out = {}
    for role in ROLES:
        phases = {p: {group: _group_gains({g: next(it) for g in gains}) for group in names}
                  for p in FAMILY_PHASES[family]}
        features = {f: _group_gains({g: next(it) for g in gains}) for f in FAMILY_FEATURES[family]} \
            if role == "slave" else {}
        out[role] = {"phases": phases, "features": features}
        if role == "slave" and FAMILY_STAGES[family]:
            out[role]["stages"] = {s: {group: _group_gains({g: next(it) for g in gains}) for group in names}
                                   for s in FAMILY_STAGES[family]}
    return out


def _slope_count(family: str, grouping: str | None = None) -> int:
    """The slave's slopes and stage offsets: the oracle vector's last entries."""
    return (len(FAMILY_FEATURES[family]) + len(FAMILY_STAGES[family]) * len(groups(family, grouping))) * \
        len(FAMILY_GAINS[family])


def dimension(family: str, kind: str, grouping: str | None = None) -> int:
    n_gains, n_groups = len(FAMILY_GAINS[family]), len(groups(family, grouping))
    if kind == "best_fixed":
        return len(ROLES) * n_groups * n_gains
    return len(ROLES) * len(FAMILY_PHASES[family]) * n_groups * n_gains + _slope_count(family, grouping)


def _decode(family: str, kind: str, x: Sequence[float], grouping: str | None = None) -> dict:
    return (decode_best_fixed if kind == "best_fixed" else decode_oracle)(family, x, grouping)


def _leaves(tree: dict, path: tuple = ()) -> dict[tuple, float]:
    """A decoded mapping's values by their key path."""
    out = {}
    for key, value in tree.items():
        out.update(_leaves(value, path + (key,)) if isinstance(value, dict) else {path + (key,): value})
    return out


def widen(family: str, kind: str, x: Sequence[float], grouping: str) -> np.ndarray:
    """A search vector of another grouping (the plane searches') as the family's own: each of its axis groups
    takes the values of the group that held its axes (plane -> axis: x and y the horizontal's, z the
    vertical's), so the widened vector acts exactly as the one it came from."""
    if len(x) != dimension(family, kind, grouping):
        raise ValueError(f"a {grouping}-grouped {family} {kind} vector has {dimension(family, kind, grouping)} "
                         f"entries, got {len(x)}")
    owner = {axis: name for name, axes in AXIS_GROUPINGS[grouping].items() for axis in axes}
    group_of = {name: owner[axes[0]] for name, axes in AXIS_GROUPINGS[FAMILY_GROUPING[family]].items()}
    # Each leaf decoded from the entries' 1-based positions (0: a gain the family does not search, e.g. self's K)
    source = _leaves(_decode(family, kind, np.arange(1.0, dimension(family, kind, grouping) + 1), grouping))
    target = _leaves(_decode(family, kind, np.arange(1.0, dimension(family, kind) + 1)))
    x = np.asarray(x, float)
    out = np.empty(dimension(family, kind))
    for path, position in target.items():
        if position:
            out[int(position) - 1] = x[int(source[tuple(group_of.get(k, k) for k in path)]) - 1]
    return out


def oracle_start(family: str, best_fixed: Sequence[float]) -> np.ndarray:
    """The oracle's vector that acts as the best fixed gains: every phase the arm's constant, no slope."""
    n_gains = len(FAMILY_GAINS[family])
    per_arm = np.asarray(best_fixed, float).reshape(len(ROLES), len(groups(family)) * n_gains)
    parts = []
    for r, role in enumerate(ROLES):
        parts += [per_arm[r]] * len(FAMILY_PHASES[family])
        if role == "slave":
            parts.append(np.zeros(_slope_count(family)))
    return np.concatenate(parts)


def bounds_of(family: str, kind: str) -> tuple[np.ndarray, np.ndarray]:
    n = dimension(family, kind)
    lo, hi = np.full(n, -1.0), np.full(n, 1.0)
    if kind == "oracle":   # the slopes and stage offsets are the last entries
        k = _slope_count(family)
        lo[-k:], hi[-k:] = -SLOPE_BOUND, SLOPE_BOUND
    return lo, hi


def policy_of(family: str, kind: str, x: Sequence[float], grouping: str | None = None):
    """The reference policy of a search vector (controllers.references)."""
    from bilateral_env.config import from_mapping
    from controllers.references import ArmGroupConstant, ArmSchedule, GroupGains, PhaseStateOracle

    decoded = _decode(family, kind, x, grouping)
    if kind == "best_fixed":
        return ArmGroupConstant({r: from_mapping(GroupGains, v, "best_fixed") for r, v in decoded.items()})
    return PhaseStateOracle({r: from_mapping(ArmSchedule, v, "oracle") for r, v in decoded.items()})


# ----------------------------------------------------------------------------- evaluation
def episode_score(family: str, kind: str, x: tuple[float, ...], ep: TrainingEpisode) -> float:
    """One training episode's score under a candidate (a worker's job)."""
    from engine.rollout import rollout_by_id

    return rollout_by_id(ep.env_id, policy_of(family, kind, x), ep.seed, subject=ep.subject, stage=ep.stage).score


def mean_scores(pool: Workers, family: str, kind: str, candidates: Sequence[np.ndarray],
                episodes: Sequence[TrainingEpisode]) -> list[float]:
    """Each candidate's mean training score; all candidate x episode jobs in one pool map."""
    jobs = [(family, kind, tuple(map(float, x)), ep) for x in candidates for ep in episodes]
    scores = np.array(pool.map(episode_score, jobs)).reshape(len(candidates), len(episodes))
    return scores.mean(axis=1).tolist()


# ----------------------------------------------------------------------------- CMA-ES with checkpoints
@dataclass(frozen=True)
class Budget:
    popsize: int
    generations: int
    sigma0: float = 0.3
    seed: int = 1


def initial_steps(family: str, kind: str, x0: Sequence[float]) -> np.ndarray | None:
    """cma's CMA_stds (per-entry factors on sigma0) for a search starting at x0: BOUND_STEP on the entries x0
    holds within BOUND_MARGIN of a bound, or None where no entry is at a bound (every entry starts alike)."""
    lo, hi = bounds_of(family, kind)
    x0 = np.asarray(x0, float)
    at_bound = (x0 - lo < BOUND_MARGIN) | (hi - x0 < BOUND_MARGIN)
    return np.where(at_bound, BOUND_STEP, 1.0) if at_bound.any() else None


def checkpoint_path(folder: Path, family: str, kind: str, suffix: str = "") -> Path:
    return folder / f"{family}_{kind}{suffix}.pkl"


def warm_start(folder: Path, family: str, kind: str, grouping: str) -> tuple[np.ndarray, float]:
    """The start a search of the family's grouping takes from another grouping's finished or stopped search of
    the same kind (--warm-start; its checkpoint beside this one's, named by the grouping: *_plane.pkl): its
    best vector, widened (the same actions), and the step size CMA-ES had reached there (search_family takes
    it where it is above the budget's)."""
    path = checkpoint_path(folder, family, kind, f"_{grouping}")
    if not path.is_file():
        raise FileNotFoundError(f"--warm-start {grouping}: no {grouping}-grouped {family} {kind} search at {path}")
    state = pickle.loads(path.read_bytes())
    return widen(family, kind, state["best_x"], grouping), float(state["es"].sigma)


def run_cma(pool: Workers, family: str, kind: str, x0: np.ndarray, budget: Budget, folder: Path,
            log: Callable[[str], None], episodes: Sequence[TrainingEpisode]) -> dict:
    """CMA-ES on the family's training episodes (maximising the mean score), resumed from its checkpoint;
    returns the search's record: the best vector and score, and the per-generation convergence."""
    import cma

    path = checkpoint_path(folder, family, kind)
    started = {"x0": [float(v) for v in x0], "popsize": budget.popsize, "sigma0": budget.sigma0, "seed": budget.seed,
               "episodes": [tuple(vars(ep).values()) for ep in episodes]}
    stds = initial_steps(family, kind, x0)
    if stds is not None:   # recorded only where set, so the checkpoints begun without it still resume
        started["stds"] = stds.tolist()
    if path.is_file():
        state = pickle.loads(path.read_bytes())
        check_resumable(state.get("started"), started, path)
        log(f"{family} {kind}: resuming at generation {len(state['history'])}")
    else:
        lo, hi = bounds_of(family, kind)
        options = {"bounds": [lo.tolist(), hi.tolist()], "popsize": budget.popsize, "seed": budget.seed,
                   "verbose": -9}
        if stds is not None:
            options["CMA_stds"] = stds.tolist()
        es = cma.CMAEvolutionStrategy(np.clip(x0, lo, hi), budget.sigma0, options)
        state = {"es": es, "history": [], "best_x": np.asarray(x0, float), "best_score": -np.inf,
                 "evaluations": 0, "wall_s": 0.0, "started": started}
    if not state["history"] and state["evaluations"] == 0:
        # The start (the oracle's: the best fixed gains; a warm start: the other search's best) is a candidate
        # too, kept at once: the search can only match or beat it on the training episodes.
        state["best_score"] = state["start_score"] = mean_scores(pool, family, kind, [state["best_x"]], episodes)[0]
        state["evaluations"] += 1
        atomic_write_bytes(path, pickle.dumps(state))
        log(f"{family} {kind}: the start scores {state['best_score']:.4f}")
    es = state["es"]
    while len(state["history"]) < budget.generations and not es.stop():
        start = time.perf_counter()
        candidates = es.ask()
        scores = mean_scores(pool, family, kind, candidates, episodes)
        es.tell(candidates, [-s for s in scores])
        best = int(np.argmax(scores))
        if scores[best] > state["best_score"]:
            state["best_score"], state["best_x"] = scores[best], np.asarray(candidates[best], float)
        state["evaluations"] += len(candidates)
        state["wall_s"] += time.perf_counter() - start
        state["history"].append({"generation": len(state["history"]) + 1, "best": round(max(scores), 6),
                                 "mean": round(float(np.mean(scores)), 6), "sigma": round(float(es.sigma), 6),
                                 "best_so_far": round(state["best_score"], 6)})
        atomic_write_bytes(path, pickle.dumps(state))
        log(f"{family} {kind}: generation {len(state['history'])}/{budget.generations} best {max(scores):.4f} "
            f"(so far {state['best_score']:.4f}) sigma {es.sigma:.3f} in {time.perf_counter() - start:.0f} s")
    return {"best_x": state["best_x"], "best_score": state["best_score"], "history": state["history"],
            "evaluations": state["evaluations"], "wall_s": state["wall_s"], "start_score": state.get("start_score"),
            "sigma0": budget.sigma0,
            "entries_at_a_bound": [] if stds is None else np.flatnonzero(stds < 1).tolist(),
            "stop": {k: str(v) for k, v in es.stop().items()}}


def check_resumable(saved: dict | None, started: dict, path: Path) -> None:
    """A checkpoint resumes only the search it began: the same start, population, step size, seed and
    training episodes (a larger generation budget is what resuming is for). The oracle's start is the
    best fixed gains: if those moved since, its checkpoint belongs to another start."""
    if saved is None:
        raise ValueError(f"{path}: a checkpoint without its start record; remove it to search again")
    changed = [key for key in started.keys() | saved.keys() if saved.get(key) != started.get(key)]
    if changed:
        raise ValueError(f"{path}: began with another {', '.join(changed)} than this search's (the oracle starts "
                         "from the best fixed gains, so a best_fixed search that moved them needs the oracle's "
                         "checkpoint removed); remove it to search again, or give the original budget")


def search_family(pool: Workers, family: str, budgets: dict[str, Budget], folder: Path,
                  log: Callable[[str], None], episodes: Sequence[TrainingEpisode] | None = None,
                  kinds: Sequence[str] = KINDS, warm: str | None = None) -> dict:
    """The family's references: best_fixed from the nominal action, then the oracle from it; or, warm, each
    from the ``warm`` grouping's search of its kind (the two independent, so ``kinds`` may name one)."""
    episodes = episodes or training_episodes(family)
    if warm is None and "best_fixed" not in kinds:
        raise ValueError("the oracle starts from the best fixed gains: search best_fixed with it, or start warm")
    found = {}
    for kind in (k for k in KINDS if k in kinds):   # best_fixed first: a cold oracle starts from it
        if warm is not None:
            x0, sigma0 = warm_start(folder, family, kind, warm)
            # At least the cold step size: the plane search's sigma is its step in the directions it searched,
            # and the per-axis ones it never explored (x apart from y) start where a cold search would. Self's
            # best_fixed, warm at the plane's 0.156, shrank to 0.128 in two generations without a better point,
            # drifting away from one the probes had found on the training episodes (search_v2 README).
            budget = dataclasses.replace(budgets[kind], sigma0=round(max(sigma0, budgets[kind].sigma0), 6))
        else:
            x0 = np.zeros(dimension(family, kind)) if kind == "best_fixed" else \
                oracle_start(family, found["best_fixed"]["best_x"])
            budget = budgets[kind]
        found[kind] = run_cma(pool, family, kind, x0, budget, folder, log, episodes)
        found[kind]["warm_start"] = warm
    return found


# ----------------------------------------------------------------------------- the references file
def _commit() -> str:
    out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=False)
    return out.stdout.strip() or "unknown"


def _rounded(tree):
    if isinstance(tree, dict):
        return {k: _rounded(v) for k, v in tree.items()}
    return round(float(tree), 4)


def _start_record(found: dict) -> dict:
    """Where a search started: its start's training score and step size, and the search it was warmed from."""
    start = {"sigma0": found["sigma0"], "warm_start": found["warm_start"]}
    if found["entries_at_a_bound"]:   # their first steps: BOUND_STEP x sigma0
        start["entries_at_a_bound"] = found["entries_at_a_bound"]
        start["bound_initial_step"] = round(BOUND_STEP, 6)
    if found["start_score"] is not None:   # the checkpoints begun before the start was scored lack it
        start["start_score"] = round(found["start_score"], 6)
    return start


def references_document(results: dict[str, dict], budgets: dict[str, Budget]) -> dict:
    """references_v2.yaml's contents: the search record (design, budget, convergence) and the families."""
    families, record = {}, {}
    for family, found in results.items():
        families[family] = {"best_fixed": _rounded(decode_best_fixed(family, found["best_fixed"]["best_x"])),
                            "oracle": _rounded(decode_oracle(family, found["oracle"]["best_x"]))}
        record[family] = {kind: {"training_score": round(found[kind]["best_score"], 6),
                                 "evaluations": found[kind]["evaluations"], "wall_s": round(found[kind]["wall_s"], 1),
                                 "generations": len(found[kind]["history"]), "stop": found[kind]["stop"],
                                 **_start_record(found[kind]), "convergence": found[kind]["history"]}
                          for kind in KINDS}
    search = {"command": "bilateral-bench search-references --patient v2", "commit": _commit(),
              "optimiser": "CMA-ES (cma package), maximising the mean training score",
              # sigma0 is in each family's record: a warm search's is the larger of its plane search's and 0.3
              "budgets": {k: {f: v for f, v in vars(b).items() if f != "sigma0"} for k, b in budgets.items()},
              "subjects": list(TRAINING_SUBJECTS), "stages": list(TRAINING_STAGES), "seeds": list(TRAINING_SEEDS),
              "episodes_per_evaluation": len(TRAINING_SUBJECTS) * len(TRAINING_STAGES) * len(TRAINING_SEEDS),
              "families": record}
    return {"search": search, "families": families}


def write_references(out: Path, results: dict[str, dict], budgets: dict[str, Budget]) -> dict:
    """Write the families searched, keeping the other families of an existing file."""
    document = references_document(results, budgets)
    if out.is_file():
        previous = yaml.safe_load(out.read_text())
        for family in set(previous.get("families", {})) - set(results):
            document["families"][family] = previous["families"][family]
            document["search"]["families"][family] = previous["search"]["families"][family]
    order = [f for f in SPASTIC_FAMILIES if f in document["families"]]
    document["families"] = {f: document["families"][f] for f in order}
    document["search"]["families"] = {f: document["search"]["families"][f] for f in order}
    header = ("# The spastic patient's (v2) searched references (controllers/references.py), written by\n"
              "# `bilateral-bench search-references --patient v2` (benchmarks/spastic_search.py: the search\n"
              "# space, the training patients and the CMA-ES budget are described there). Do not edit by hand.\n")
    atomic_write_bytes(out, (header + yaml.safe_dump(document, sort_keys=False)).encode())
    return document


def search(families: Sequence[str], out: Path, checkpoints: Path, budgets: dict[str, Budget], workers: int = 2,
           log: Callable[[str], None] = print, episodes: dict[str, Sequence[TrainingEpisode]] | None = None,
           ray: str | None = None, kinds: Sequence[str] = KINDS, warm: str | None = None) -> dict | None:
    """Search each family (search_family) and write ``out``; with one of the ``kinds`` alone (a warm search
    run as two processes), write nothing: the run naming both, once both have ended, writes the file.
    ``episodes``: per family, training episodes other than the default design (tests); ``ray``: the
    episodes as Ray tasks."""
    checkpoints.mkdir(parents=True, exist_ok=True)
    with Workers(workers, ray) as pool:
        results = {family: search_family(pool, family, budgets, checkpoints, log, (episodes or {}).get(family),
                                         kinds, warm)
                   for family in families}
    if set(kinds) != set(KINDS):
        return None
    return write_references(out, results, budgets)
