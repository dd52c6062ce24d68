"""``bilateral-bench shift``: learned schedulers beside fuzzy under distribution shift (issue 21, item 7).

    bilateral-bench shift --policies fuzzy best_fixed models/distill_active_seed0/model.zip
                          [--family active] [--patient v1] [--seeds 3] [--shifts ...] --out DIR

A learned scheduler is fitted to the training population (agents/population.py); a clinic meets
patients and set-ups outside it. Each shift below changes one thing of the benchmark's held-out
episodes (S8-S10 x stages 5-7 x the first ``--seeds`` benchmark seeds, the family's env ids alternating
as in ``benchmark``), the rest nominal; ``nominal`` is the in-range design itself:

- ``arm_75cm``, ``arm_100cm``: every held-out subject's arm length (acromion to grip, configs/subjects.yaml)
  set to 0.75 / 1.00 m; paper 000's subjects span 0.835-0.911 m (Table 3), 004's P05F-P95M 0.663-0.814.
- ``spasticity_max``: stage 5 only, the affected arm's spasticity at the largest value its config
  accepts (bilateral_env/patient.py ArmProfile: velocity-dependent reflex gain 2.0, spasm torque 10 N m;
  v2 adds spasticity.py's reflex stiffness and strength 20 and clonus 5 N m, the bounds that
  tests/test_spasticity.py shows stable).
- ``sensor_bias_5n``: a 5 N bias on both F/T sensors' vertical axis after taring (sensors.py
  ``bias_offset``: an uncompensated 0.5 kg of tool mass), on top of the drawn 0.3 N.
- ``reaction_delay_300ms``: the patient's visuomotor delay 0.3 s (configs/patient.yaml 0.10 s; training
  draws it within agents/config.py's population range).

Per shift and policy: the mean score on the fixed scale of ``benchmark`` (benchmarks/normalisation.py:
0 = the worse constant extreme, 1 = the oracle, both measured on the nominal held-out design) with a
95 % bootstrap CI, the raw mean, safety stops / episodes with their reasons, and each learned policy's
paired difference against fuzzy (same env id, subject, stage, seed; engine/stats.py). A thin command over
the experiment engine (engine/experiment.py) with the benchmark's own episode function and store
(resumable, atomic; ``--ray``); a shift's parameters are part of each episode's key, so a changed shift
never reuses a stale result. Outputs under ``--out``:
``episodes/``, ``episodes.csv``, ``summary.json``, ``report.md``.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import functools
import json
import re
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks import benchmark as bench
from benchmarks.normalisation import normalised_or_why
from benchmarks.runner import BadInputError
from controllers import registry
from engine.atomic import atomic_write_bytes, check_output_dir
from engine.experiment import run_experiment
from engine.keys import model_sha256
from engine.scaleout import add_ray_argument
from engine.stats import Difference, bootstrap_ci, paired_difference

AGAINST = "fuzzy"   # what every policy is paired against (not a reference policy of the benchmark)
DEFAULT_POLICIES = ("fuzzy", "best_fixed")
DEFAULT_SEEDS = 3
# The strongest spasticity the configs accept (their bounds), per patient version.
_V1_SPASTICITY_MAX = {"stages": {5: {"spasticity_gain": 2.0, "spasm_torque": 10.0}}}
_V2_SPASTICITY_MAX = {**_V1_SPASTICITY_MAX,
                      "spastic": {"stages": {5: {"reflex_stiffness": [20.0, 20.0], "reflex_max_torque": [20.0, 20.0],
                                                 "clonus_torque": 5.0}}}}


@dataclass(frozen=True)
class Shift:
    """One change of the held-out episodes: patient overrides (per patient version), an arm length, the
    stages it applies to."""

    name: str
    what: str
    patient: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)   # version -> patient overrides
    arm_length: float | None = None                                           # m, every subject's
    stages: tuple[int, ...] | None = None                                     # None: the design's

    def spec(self, version: str) -> str:
        """The shift's parameters for ``version`` as canonical JSON: part of every episode's key."""
        return json.dumps({"patient": self.patient.get(version, {}), "arm_length": self.arm_length},
                          sort_keys=True, separators=(",", ":"))


SHIFTS = (
    Shift("nominal", "the held-out design itself (in range)"),
    Shift("arm_75cm", "arm length 0.75 m", arm_length=0.75),
    Shift("arm_100cm", "arm length 1.00 m", arm_length=1.00),
    Shift("spasticity_max", "stage 5 at the strongest spasticity the config accepts",
          patient={"v1": _V1_SPASTICITY_MAX, "v2": _V2_SPASTICITY_MAX}, stages=(5,)),
    Shift("sensor_bias_5n", "5 N bias on both sensors' vertical axis",
          patient={v: {"sensor": {"bias_offset": [0.0, 0.0, 5.0]}} for v in ("v1", "v2")}),
    Shift("reaction_delay_300ms", "the patient's reaction delay 0.3 s",
          patient={v: {"reaction_delay": 0.3} for v in ("v1", "v2")}),
)
SHIFT_NAMES = tuple(s.name for s in SHIFTS)


@functools.cache
def configs_with_arm_length(arm_length: float):
    """The shipped configs with every subject's arm length replaced (validated as the file would be)."""
    from bilateral_env.config import replace_checked
    from bilateral_env.physics import default_configs

    configs = default_configs()
    subjects = {sid: replace_checked(s, {"arm_length": arm_length}, f"subjects.{sid}")
                for sid, s in configs.subjects.subjects.items()}
    return dataclasses.replace(configs, subjects=dataclasses.replace(configs.subjects, subjects=subjects))


@dataclass(frozen=True)
class ShiftedEpisode(bench.BenchmarkEpisode):
    """A benchmark episode under a shift: its name and its parameters (:meth:`Shift.spec`)."""

    shift: str = "nominal"
    shift_spec: str = "{}"

    def env_kwargs(self) -> dict[str, Any]:
        spec = json.loads(self.shift_spec)
        kwargs = super().env_kwargs()
        if spec.get("patient"):
            kwargs["patient"] = copy.deepcopy(spec["patient"])
        if spec.get("arm_length") is not None:
            kwargs["configs"] = configs_with_arm_length(float(spec["arm_length"]))
        return kwargs


def shifted_row(key: str, config: ShiftedEpisode, document: dict[str, Any]) -> dict[str, Any]:
    """The benchmark's row of the episode with its shift beside the family."""
    row = bench.episode_row(key, config, document)
    return {"family": row.pop("family"), "shift": config.shift, **row}


SHIFTED = dataclasses.replace(bench.BENCHMARK, row=shifted_row)


def shifted_episodes(spec: str, sha256: str, family: str, design: bench.BenchmarkDesign, shift: Shift
                     ) -> list[ShiftedEpisode]:
    """The benchmark's episodes of ``family`` under ``shift`` (its stages only, where it names some)."""
    episodes = bench.family_episodes(spec, family, design, sha256)
    return [ShiftedEpisode(**dataclasses.asdict(e), shift=shift.name, shift_spec=shift.spec(design.patient))
            for e in episodes if shift.stages is None or e.stage in shift.stages]


def shift_design(patient: str, n_seeds: int, quick: bool) -> bench.BenchmarkDesign:
    """The benchmark's held-out design of ``patient`` with its first ``n_seeds`` seeds."""
    base = bench.DESIGNS[patient, quick]
    if not 1 <= n_seeds <= len(base.seeds):
        raise BadInputError(f"--seeds must be 1..{len(base.seeds)} (the design's seeds), got {n_seeds}")
    return dataclasses.replace(base, seeds=base.seeds[:n_seeds])


# ------------------------------------------------------------------------------------- statistics

def fixed_scale(family: str, frame) -> tuple[Any, str]:
    """(the normalised scores of ``frame``'s raw scores on the committed fixed scale, "") or (None, why
    there is none: the scale belongs to other env ids, e.g. the v1 ids where the frame ran the v2 ones)."""
    return normalised_or_why(family, frame["env_id"], frame["raw"].to_numpy())


def shift_stats(frame, column: str) -> dict[str, dict[str, dict[str, Any]]]:
    """shift -> policy -> mean, CI, raw mean, stops, episodes and stop reasons (the quantity the watchdog
    stopped on -> the episodes it stopped, and the largest value it read)."""
    stats: dict[str, dict[str, dict[str, Any]]] = {}
    for shift, rows in frame.groupby("shift", sort=False):
        stats[shift] = {}
        for policy, policy_rows in rows.groupby("policy", sort=False):
            values = policy_rows[column].to_numpy(dtype=np.float64)
            reasons = stop_reasons(policy_rows.loc[policy_rows["stopped"], "stop_reason"])
            stats[shift][policy] = {"mean": float(values.mean()), "ci": list(bootstrap_ci(values)),
                                    "raw_mean": float(policy_rows["raw"].mean()),
                                    "stops": int(policy_rows["stopped"].sum()), "episodes": len(policy_rows),
                                    "stop_reasons": reasons}
    return stats


def stop_reasons(reasons) -> dict[str, dict[str, Any]]:
    """The watchdog's stop reasons (``"<quantity> (<value>) at substep <n>"``, bilateral_env/safety.py) by
    quantity: how many episodes, and the largest value read where the reason gives one (else None)."""
    out: dict[str, dict[str, Any]] = {}
    for reason in reasons:
        quantity, detail = re.match(r"(\S+)(?: \(([^)]*)\))?", str(reason)).groups()
        entry = out.setdefault(quantity, {"episodes": 0, "largest": None})
        entry["episodes"] += 1
        try:
            value = float(detail)
        except (TypeError, ValueError):   # a reason without a number (a range check, the simulator's warnings)
            continue
        entry["largest"] = value if entry["largest"] is None else max(entry["largest"], value)
    return out


def reason_text(quantity: str, reason: dict[str, Any]) -> str:
    """``handle_speed x 5 (up to 0.254)``: a quantity's stops and the largest value read, where there is one."""
    largest = "" if reason["largest"] is None else f" (up to {reason['largest']:g})"
    return f"{quantity} x {reason['episodes']}{largest}"


def against_fuzzy(frame, column: str) -> dict[str, dict[str, Difference]]:
    """shift -> policy -> the paired difference policy - fuzzy over the shift's episodes."""
    return {shift: {policy: paired_difference(rows, policy, AGAINST, column, bench.PAIR_COLUMNS)
                    for policy in rows["policy"].unique() if policy != AGAINST}
            for shift, rows in frame.groupby("shift", sort=False) if AGAINST in set(rows["policy"])}


# ------------------------------------------------------------------------------------- outputs

def report_markdown(stats, diffs, family: str, design: bench.BenchmarkDesign, column: str, scale_note: str,
                    shifts: Sequence[Shift], wall_s: float, episodes_run: int) -> str:
    score = "normalised (fixed scale)" if column == "normalised" else "raw"
    lines = [f"# Safety and score under distribution shift: {family} family, {design.patient} patient", "",
             f"Episodes: subjects {', '.join(design.subjects)} x Brunnstrom stages "
             f"{', '.join(map(str, design.stages))} x {len(design.seeds)} benchmark seeds per shift (a shift that "
             "names stages runs those only); one thing changed per shift, the rest nominal "
             "(benchmarks/shift.py). Score: " + (
                 "the benchmark's fixed scale (benchmarks/reference_scores.json: 0 = the worse constant extreme, "
                 "1 = the oracle, measured on the nominal held-out design)" if column == "normalised" else
                 f"raw (no fixed scale: {scale_note})") + "; 95 % percentile bootstrap CIs over the episodes. "
             f"Stops: episodes the safety watchdog ended. This run computed {episodes_run} episodes in "
             f"{wall_s:.0f} s.", "", "| shift | what |", "|---|---|"]
    lines += [f"| {s.name} | {s.what} |" for s in shifts if s.name in stats]
    policies = list(dict.fromkeys(p for by_policy in stats.values() for p in by_policy))
    lines += ["", f"## Score ({score}) and stops per shift", "",
              "| shift | " + " | ".join(policies) + " |", "|---|" + "---|" * len(policies)]
    for shift, by_policy in stats.items():
        cells = [f"{bench.with_ci(s['mean'], tuple(s['ci']))}, {s['stops']} / {s['episodes']} stops"
                 if (s := by_policy.get(p)) else "n/a" for p in policies]
        lines.append(f"| {shift} | " + " | ".join(cells) + " |")
    lines += ["", f"## Paired against {AGAINST} (a - {AGAINST}, {score}; stops beside {AGAINST}'s)", "",
              "| shift | policy | mean [95 % CI] | pairs | stops (policy / fuzzy) | no more stops than fuzzy |",
              "|---|---|---|---|---|---|"]
    for shift, by_policy in diffs.items():
        for policy, c in by_policy.items():
            mine, ref = stats[shift][policy]["stops"], stats[shift][AGAINST]["stops"]
            lines.append(f"| {shift} | {policy} | {bench.with_ci(c.mean, c.ci)} | {c.pairs} | {mine} / {ref} | "
                         f"{'yes' if mine <= ref else 'no'} |")
    reasons = [(shift, p, s["stop_reasons"]) for shift, by_policy in stats.items() for p, s in by_policy.items()
               if s["stop_reasons"]]
    if reasons:
        lines += ["", "Stop reasons (the quantity the watchdog stopped on: episodes, the largest value read):", ""]
        lines += [f"- {shift}, {p}: " + "; ".join(reason_text(q, r) for q, r in sorted(rs.items()))
                  for shift, p, rs in reasons]
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------------- running

def run_shifts(policies: Sequence[str], family: str = "active", design: bench.BenchmarkDesign = bench.FULL,
               shifts: Sequence[Shift] = SHIFTS, out_dir: str | Path = "results/shift", workers: int = 2,
               progress: bool = True, ray: str | None = None) -> dict[str, Any]:
    """Run (or reuse) every policy x shift x episode; write the outputs; return summary.json's document."""
    policies = list(policies)
    bench.validate(policies, [family], design)
    if AGAINST not in policies:
        raise BadInputError(f"the policies must include {AGAINST!r}: every shift is read beside it")
    out_dir, start = Path(out_dir), time.perf_counter()
    configs = [config for spec in policies for shift in shifts
               for config in shifted_episodes(spec, model_sha256(spec), family, design, shift)]
    frame = run_experiment(SHIFTED, configs, out_dir, workers, progress, ray)
    normalised, scale_note = fixed_scale(family, frame)
    column = "raw" if normalised is None else "normalised"
    if normalised is not None:
        frame["normalised"] = normalised
    stats, diffs = shift_stats(frame, column), against_fuzzy(frame, column)
    summary = {"family": family, "patient": design.patient, "score": column, "shifts": stats,
               "against_fuzzy": {s: {p: {"mean": c.mean, "ci": list(c.ci), "pairs": c.pairs} for p, c in d.items()}
                                 for s, d in diffs.items()}}
    atomic_write_bytes(out_dir / "episodes.csv", frame.to_csv(index=False).encode())
    atomic_write_bytes(out_dir / "summary.json", (json.dumps(summary, indent=2) + "\n").encode())
    atomic_write_bytes(out_dir / "report.md", report_markdown(stats, diffs, family, design, column, scale_note,
                                                              shifts, time.perf_counter() - start,
                                                              frame.attrs["episodes_run"]).encode())
    return summary


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--policies", nargs="+", default=list(DEFAULT_POLICIES),
                        help=f"policy names {list(registry.names())} or agent .zip paths; must include "
                             f"{AGAINST} (default: {' '.join(DEFAULT_POLICIES)})")
    parser.add_argument("--family", default="active", help="the family whose episodes are shifted")
    parser.add_argument("--patient", choices=("v1", "v2"), default="v1", help="the benchmark patient (v1, v2)")
    parser.add_argument("--shifts", nargs="+", choices=SHIFT_NAMES, default=list(SHIFT_NAMES),
                        help="the shifts to run (default: all)")
    parser.add_argument("--seeds", type=int, default=DEFAULT_SEEDS,
                        help=f"the first N benchmark seeds per subject and stage (default {DEFAULT_SEEDS})")
    parser.add_argument("--quick", action="store_true", help="the benchmark's --quick design (a smoke run)")
    parser.add_argument("--out", required=True, help="results folder (resumed if it holds a run)")
    parser.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_ray_argument(parser)


def main(args: argparse.Namespace) -> int:
    design = shift_design(args.patient, args.seeds, args.quick)
    shifts = [s for s in SHIFTS if s.name in args.shifts]
    summary = run_shifts(args.policies, args.family, design, shifts, check_output_dir(args.out, "--out"),
                         args.workers, progress=not args.no_progress, ray=args.ray)
    episodes = sum(s["episodes"] for by_policy in summary["shifts"].values() for s in by_policy.values())
    print(f"{episodes} episodes -> {Path(args.out) / 'report.md'}")
    return 0
