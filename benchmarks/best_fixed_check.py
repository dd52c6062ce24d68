"""``bilateral-bench check-best-fixed``: does any nearby constant action beat the searched best_fixed?

Issue 20 asks that no per-arm or per-axis constant action beat the committed best_fixed by more than
0.02 normalised on the benchmark's held-out design: a search that stopped short would leave one that
does. The probes are the 12-value constant actions one step (``--delta``) from best_fixed's action along
each component the family's gains act on: per arm (master, slave), per axis (x, y, z: a family searched
with the plane grouping ties x and y together as its horizontal group, the probes do not) and per gain
(U_B, U_K; the self family's U_K has no effect and is not probed), clipped to [-1, 1] (a component
already at a bound has one probe).

Each probe runs the design's episodes (the benchmark's: held-out subjects x stages x seeds, the same
env ids); its paired difference to best_fixed on the same episodes is normalised on a benchmark run's
two scales: D4RL's (0 = the worse of limp and stiff, 1 = the oracle) and the headroom scale (0 = the
better of them; benchmarks/headroom.py), the limit applying on each. ``--benchmark DIR`` names that
run: its episodes.csv also gives best_fixed's scores, so it must have run best_fixed, limp, stiff and
the oracle on this design. Each probe's scores are
written to ``--out`` as it finishes (atomically), so an interrupted check resumes with the probes left.

    bilateral-bench check-best-fixed --patient v2 --benchmark docs/results/benchmark --out DIR [--families ...]
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from bilateral_env import PATIENT_FAMILIES
from bilateral_env.config import UserError
from bilateral_env.layout import ROLES
from engine.atomic import atomic_write_bytes
from engine.stats import bootstrap_ci
from engine.workers import Workers

AXES = ("x", "y", "z")
GAIN_COMPONENTS = {"damping": "U_B", "stiffness": "U_K"}
LIMIT = 0.02   # issue 20: no constant beats best_fixed by more than this, normalised (on each scale)


def probe_actions(base: np.ndarray, gains: Sequence[str], delta: float) -> dict[str, np.ndarray]:
    """Name -> the 12-value action ``base`` moved by +-delta along one arm's one axis's one gain."""
    from bilateral_env.layout import action_from_gains, gains_from_action

    u_b, u_k = gains_from_action(np.asarray(base, float))
    probes: dict[str, np.ndarray] = {}
    for gain in gains:
        for r, role in enumerate(ROLES):
            for a, axis in enumerate(AXES):
                for sign in (1.0, -1.0):
                    b, k = u_b.copy(), u_k.copy()
                    moved = b if gain == "damping" else k
                    moved[r, a] = float(np.clip(moved[r, a] + sign * delta, -1.0, 1.0))
                    action = action_from_gains(b, k).astype(np.float32)
                    if not np.array_equal(action, np.asarray(base, np.float32)) and \
                            not any(np.array_equal(action, p) for p in probes.values()):
                        probes[f"{role} {axis} {GAIN_COMPONENTS[gain]} {sign * delta:+g}"] = action
    return probes


class ConstantAction:
    """One 12-value action every step."""

    def __init__(self, action: np.ndarray) -> None:
        self.action = np.asarray(action, np.float32)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return self.action.copy(), state


def probe_score(job: tuple[tuple[float, ...], str, str, int, int, int | None]) -> float:
    """One episode's raw score under a constant action (worker process)."""
    import gymnasium as gym

    import bilateral_env  # noqa: F401  (registers the ids)
    from engine.rollout import rollout

    action, env_id, subject, stage, seed, max_steps = job
    env = gym.make(env_id, subject=subject, stage=stage)
    try:
        return rollout(env, ConstantAction(np.array(action)), seed, max_steps=max_steps).score
    finally:
        env.close()


def family_rows(frame, family: str):
    """best_fixed's episodes of the family in a benchmark frame, and the spans of the family's two scales
    (D4RL's, oracle - the worse of limp and stiff, and the headroom scale's, oracle - the better:
    benchmarks/headroom.py), from the run's mean raw scores; a span that is not positive is NaN."""
    from benchmarks.benchmark import PAIR_COLUMNS
    from benchmarks.headroom import missing_references, ordered_extremes

    rows = frame[frame["family"] == family]
    means = rows.groupby("policy")["raw"].mean().to_dict()
    missing = missing_references(list(means), ("limp", "stiff", "oracle", "best_fixed"))
    if missing:
        raise UserError(f"the benchmark run has no scale for {family!r}: {missing}")
    better, worse = ordered_extremes(means)
    spans = {scale: means["oracle"] - means[zero] for scale, zero in (("d4rl", worse), ("headroom", better))}
    if not spans["d4rl"] > 0:
        raise UserError(f"the benchmark run has no scale for {family!r}: the oracle is not above {worse}")
    spans = {scale: span if span > 0 else float("nan") for scale, span in spans.items()}
    return rows[rows["policy"] == "best_fixed"].sort_values(list(PAIR_COLUMNS)), spans


def check_family(pool: Workers, family: str, patient: str, frame, out: Path, delta: float,
                 references: Path | None = None, max_steps: int | None = None, log=print) -> dict:
    """The family's probes (resumed from ``out``), their paired normalised differences to best_fixed
    (``references``: the references_v2.yaml whose best_fixed the benchmark ran; default the package's)."""
    from benchmarks.benchmark import PAIR_COLUMNS
    from controllers.references import SpasticReferencesConfig, make_spastic_reference

    fixed, spans = family_rows(frame, family)
    base = make_spastic_reference("best_fixed", family, SpasticReferencesConfig.load(references)).action
    gains = ("damping",) if family == "self" else tuple(GAIN_COMPONENTS)
    episodes = [tuple(row) for row in fixed[list(PAIR_COLUMNS)].itertuples(index=False)]
    named_episodes = [list(map(str, e)) for e in episodes]
    results = {}
    for name, action in probe_actions(base, gains, delta).items():
        path = out / family / f"{name.replace(' ', '_')}.json"
        stored = json.loads(path.read_text()) if path.is_file() else None
        # A stored probe is reused only for the same action on the same episodes (a store of another
        # design, or of another best_fixed, is run again).
        if stored is not None and stored["action"] == action.tolist() and stored["episodes"] == named_episodes:
            raws = np.array(stored["raw"])
        else:
            jobs = [(tuple(map(float, action)), env_id, subject, int(stage), int(seed), max_steps)
                    for env_id, subject, stage, seed in episodes]
            raws = np.array(pool.map(probe_score, [(job,) for job in jobs]))
            atomic_write_bytes(path, json.dumps({"action": action.tolist(), "episodes": named_episodes,
                                                 "raw": raws.tolist()}).encode())
        raw_diff = raws - fixed["raw"].to_numpy()
        diff = raw_diff / spans["d4rl"]
        results[name] = {"mean": float(diff.mean()), "ci": [float(v) for v in bootstrap_ci(diff)],
                         "headroom_mean": float(raw_diff.mean() / spans["headroom"]),
                         "better_in": int((diff > 0).sum()), "episodes": len(diff)}
        log(f"{family} {name}: {diff.mean():+.4f} (D4RL scale) vs best_fixed")
    worst = max(results.items(), key=lambda item: item[1]["mean"])
    largest_headroom = max(r["headroom_mean"] for r in results.values())
    return {"probes": results, "largest": {"probe": worst[0], **worst[1]},
            "passes": {"d4rl": worst[1]["mean"] <= LIMIT, "headroom": bool(largest_headroom <= LIMIT)},
            "delta": delta, "patient": patient}


def _passes_text(passes: dict[str, bool]) -> str:
    return ", ".join(f"{'passes' if ok else 'FAILS'} on the {scale} scale" for scale, ok in passes.items())


def report_markdown(checks: dict[str, dict]) -> str:
    lines = ["# Is best_fixed the best constant? (bilateral-bench check-best-fixed)", "",
             "Probes: best_fixed's 12-value action moved by +-delta along one arm's one axis's one gain; each "
             "probe's paired difference to best_fixed on the benchmark's episodes, normalised on the benchmark's "
             "D4RL scale (0 = the worse of limp and stiff, 1 = the oracle) and on the headroom scale (0 = the "
             f"better of them: benchmarks/headroom.py); limit {LIMIT} on each (issue 20).", ""]
    for family, check in checks.items():
        largest = check["largest"]
        lines += [f"## {family}: {_passes_text(check['passes'])} (delta {check['delta']:g})", "",
                  f"Largest: {largest['probe']} {largest['mean']:+.4f} [{largest['ci'][0]:+.4f}, "
                  f"{largest['ci'][1]:+.4f}] (D4RL), {largest['headroom_mean']:+.4f} (headroom), better in "
                  f"{largest['better_in']} of {largest['episodes']}.", "",
                  "| probe | D4RL vs best_fixed [95 % CI] | headroom | better in |", "|---|---|---|---|"]
        for name, r in sorted(check["probes"].items(), key=lambda item: -item[1]["mean"]):
            lines.append(f"| {name} | {r['mean']:+.4f} [{r['ci'][0]:+.4f}, {r['ci'][1]:+.4f}] | "
                         f"{r['headroom_mean']:+.4f} | {r['better_in']} / {r['episodes']} |")
        lines.append("")
    return "\n".join(lines)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--patient", choices=("v2",), default="v2",
                        help="the spastic patient's references (the only ones searched per arm and axis)")
    parser.add_argument("--benchmark", type=Path, required=True,
                        help="a benchmark output folder (its episodes.csv: best_fixed, limp, stiff, oracle)")
    parser.add_argument("--out", type=Path, required=True, help="folder of the probes' scores and the report")
    parser.add_argument("--families", nargs="+", default=None, help="families to check (default: the benchmark's)")
    parser.add_argument("--references", type=Path, default=None,
                        help="the references_v2.yaml the benchmark ran (default: the package's)")
    parser.add_argument("--delta", type=float, default=0.25, help="the probes' step in the action (default 0.25)")
    parser.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")


def main(args: argparse.Namespace) -> int:
    import pandas as pd

    csv = args.benchmark / "episodes.csv"
    if not csv.is_file():
        raise UserError(f"{csv}: no benchmark episodes (run bilateral-bench benchmark --patient v2 first)")
    if not 0.0 < args.delta <= 2.0:
        raise UserError(f"--delta must be in (0, 2], got {args.delta}")
    frame = pd.read_csv(csv)
    families = args.families or sorted(set(frame["family"]))
    unknown = sorted(set(families) - set(PATIENT_FAMILIES[args.patient]))
    if unknown:
        raise UserError(f"unknown families {unknown}; valid: {sorted(PATIENT_FAMILIES[args.patient])}")
    with Workers(args.workers) as pool:
        checks = {f: check_family(pool, f, args.patient, frame, args.out, args.delta, args.references)
                  for f in families}
    atomic_write_bytes(args.out / "summary.json", json.dumps(checks, indent=1).encode())
    atomic_write_bytes(args.out / "report.md", report_markdown(checks).encode())
    print(report_markdown(checks))
    return 0 if all(all(c["passes"].values()) for c in checks.values()) else 1
