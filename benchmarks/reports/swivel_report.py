"""``bilateral-bench swivel-report``: 002's swivel-angle predictors against the simulated patient's arm.

    bilateral-bench swivel-report --out docs/results/swivel [--quick] [--workers 2] [--ray [ADDRESS]]

Each episode of the design (env ids x subjects, one seed, the fuzzy baseline) records the shoulder,
elbow and wrist centres of both arms at every control step; the affected arm's measured swivel (002
eqs. 1-2, shoulder-wrist axis) is then predicted by each redundancy resolution of swivel_predictors.py:
I (motion efficiency toward the mouth), II (minimum joint work) and III (minimum joint-angle change),
both from the posture measured at the start and stepped every 10 ms on the wrist path interpolated
between the 100 ms samples, T (the mirrored unaffected arm's swivel, 002's bilateral transmission) and,
as the floor any predictor must beat, "hold" (the start swivel held: the patient's tone holds the swivel
about its start value). Per episode: the mean and SD of the absolute prediction error (deg), as 002 Fig. 9.

Writes report.md, swivel_errors.csv (one row per episode and predictor) and swivel_errors.png (the
distributions of the per-episode mean and SD per predictor, 002 Fig. 9 style), each atomically.
"""

from __future__ import annotations

import argparse
import csv
import io
import sys
import time
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from engine.scaleout import add_ray_argument
from engine.stats import median_iqr
from engine.workers import run_jobs

DESIGN_ENVS = ("BilateralPassive-v1", "BilateralActive-v1", "BilateralSelfMimic-v1", "BilateralSelfCooperative-v1")
DESIGN_SUBJECTS = tuple(f"S{i}" for i in range(1, 11))
QUICK_ENVS = ("BilateralActive-v1", "BilateralSelfCooperative-v1")
QUICK_SUBJECTS = ("S1", "S2")
QUICK_STEPS = 150
TRIAL_SECONDS = 2.0   # II and III also restarted from the measured posture this often: 002's trials are single reaches
PREDICTORS = {
    "I": "max. motion efficiency toward the mouth (002 2.4.1)",
    "II": "min. work in joint space (002 eqs. 51-53)",
    "III": "min. joint-angle change (002 eq. 54)",
    f"II/{TRIAL_SECONDS:g}s": f"II restarted from the measured posture every {TRIAL_SECONDS:g} s",
    f"III/{TRIAL_SECONDS:g}s": f"III restarted from the measured posture every {TRIAL_SECONDS:g} s",
    "T": "transmitted: mirrored unaffected arm (002 2.3)",
    "hold": "start swivel held (floor, not in 002)",
}
TONE_SUBJECTS = 2      # subjects of the tone-target check (start vs transmitted)
TONE_FIELDS = ("env_id", "subject", "seed", "swivel_target", "gap_hand_axis_deg", "gap_wrist_axis_deg")
CSV_FIELDS = ("env_id", "protocol", "subject", "seed", "steps", "transmission_applies", "measured_sd_deg",
              "predictor", "mean_abs_error_deg", "sd_abs_error_deg", "mean_error_deg")


class EpisodeArms(NamedTuple):
    """One episode's arm joint centres at the control rate (the reset's sample first)."""

    env_id: str
    protocol: str
    subject: str
    seed: int
    joints: np.ndarray             # (n, 2, 3, 3): sample, arm (unaffected, affected), (shoulder, elbow, wrist)
    hands: np.ndarray              # (n, 2, 3): the grip sites, where the patient tone's swivel axis ends
    dt: float
    transmission_applies: bool     # the exercise mirrors the arms across the sagittal plane


def record_episode(env_id: str, subject: str, seed: int, policy: str = "fuzzy", max_steps: int | None = None,
                   patient: dict[str, Any] | None = None) -> EpisodeArms:
    """Roll out ``env_id`` (with the ``patient`` config overrides) for ``subject`` under ``policy``
    (engine.rollout) and keep the arms' joint centres (Physics.arm_joint_centres) and hands after the
    reset and after every step."""
    import gymnasium as gym

    import bilateral_env  # noqa: F401  (registers the env ids)
    from bilateral_env.protocols import SAGITTAL_REFLECTION
    from engine.policies import load_policy
    from engine.rollout import rollout

    env = gym.make(env_id, subject=subject, patient=patient or {})
    try:
        physics = env.unwrapped.physics
        joints, hands = [], []

        def keep(k: int, info: dict[str, Any]) -> None:
            joints.append(physics.arm_joint_centres())
            hands.append(physics.hand_positions())
        episode = rollout(env, load_policy(policy), seed, max_steps=max_steps, on_step=keep)
        applies = bool(np.array_equal(env.unwrapped.mirror.R, SAGITTAL_REFLECTION))
        return EpisodeArms(env_id, episode.protocol, subject, seed, np.array(joints), np.array(hands), physics.dt,
                           applies)
    finally:
        env.close()


def predict_swivels(episode: EpisodeArms) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The affected arm's measured swivel (n,) and each predictor's (n,), radians (PREDICTORS)."""
    from benchmarks.reports import swivel_predictors as swivel
    from bilateral_env.layout import side_sign
    from bilateral_env.physics import default_configs, subject_arm
    from bilateral_env.swivel import shoulder_wrist_swivel, transmitted_swivel

    arm = subject_arm(default_configs(), episode.subject)
    side = side_sign("slave")
    shoulder, elbow, wrist = (episode.joints[:, 1, i] for i in range(3))
    measured = shoulder_wrist_swivel(shoulder, elbow, wrist)
    path = swivel.resample_path(shoulder, wrist, episode.dt)
    every = int(round(episode.dt / path.dt))   # the search's periods per control sample
    trial = int(round(TRIAL_SECONDS / episode.dt))

    def searched(make_criterion, window):
        """II or III from the measured posture at the start of each window of ``window`` samples."""
        out = np.empty_like(measured)
        for a in range(0, len(measured), window):
            b = min(a + window, len(measured))
            span = slice(a * every, (b - 1) * every + 1)
            part = swivel.ArmPath(path.shoulder[span], path.wrist[span], path.dt)
            out[a:b] = swivel.search_swivel_path(part, measured[a], arm, side, make_criterion())[::every]
        return out

    def min_work():
        return swivel.MinJointWork(swivel.ArmDynamics(arm, side), path.dt)
    whole = len(measured)
    return measured, {
        "I": swivel.max_motion_efficiency_swivel(shoulder, wrist, arm),
        "II": searched(min_work, whole),
        "III": searched(swivel.MinJointAngleChange, whole),
        f"II/{TRIAL_SECONDS:g}s": searched(min_work, trial),
        f"III/{TRIAL_SECONDS:g}s": searched(swivel.MinJointAngleChange, trial),
        "T": transmitted_swivel(*(episode.joints[:, 0, i] for i in range(3))),
        "hold": np.full_like(measured, measured[0]),
    }


def episode_rows(episode: EpisodeArms) -> list[dict[str, Any]]:
    """One CSV row per predictor: the mean and SD of |prediction - measured| over the episode (deg, as
    002 Fig. 9), and the signed mean (the bias)."""
    from bilateral_env.swivel import wrap

    measured, predictions = predict_swivels(episode)
    base = {"env_id": episode.env_id, "protocol": episode.protocol, "subject": episode.subject,
            "seed": episode.seed, "steps": len(measured) - 1, "transmission_applies": episode.transmission_applies,
            "measured_sd_deg": float(np.rad2deg(np.std(np.unwrap(measured))))}
    rows = []
    for name, predicted in predictions.items():
        error = np.rad2deg(wrap(predicted - measured))
        rows.append(base | {"predictor": name, "mean_abs_error_deg": float(np.mean(np.abs(error))),
                            "sd_abs_error_deg": float(np.std(np.abs(error))), "mean_error_deg": float(np.mean(error))})
    return rows


def tone_target_row(episode: EpisodeArms, target: str) -> dict[str, Any]:
    """How far the affected arm's swivel is from the transmitted one (T) over an episode run with the
    patient's ``swivel_target`` (patient.yaml): mean |gap| (deg) about the shoulder-hand axis, the one the
    tone holds, and about 002's shoulder-wrist axis."""
    from bilateral_env.swivel import shoulder_wrist_swivel, transmitted_swivel, wrap

    shoulders, elbows = episode.joints[:, :, 0], episode.joints[:, :, 1]
    gaps = {}
    for name, ends in (("hand", episode.hands), ("wrist", episode.joints[:, :, 2])):
        gap = shoulder_wrist_swivel(shoulders[:, 1], elbows[:, 1], ends[:, 1]) - transmitted_swivel(
            shoulders[:, 0], elbows[:, 0], ends[:, 0])
        gaps[f"gap_{name}_axis_deg"] = float(np.mean(np.abs(np.rad2deg(wrap(gap)))))
    return {"env_id": episode.env_id, "subject": episode.subject, "seed": episode.seed, "swivel_target": target,
            **gaps}


def _episode_job(job: tuple[str, str, str, int, int | None]) -> list[dict[str, Any]]:
    """("predict", ...): the predictors' rows; ("start" or "transmitted", ...): the tone target's row."""
    kind, env_id, subject, seed, max_steps = job
    if kind == "predict":
        return episode_rows(record_episode(env_id, subject, seed, max_steps=max_steps))
    episode = record_episode(env_id, subject, seed, max_steps=max_steps,
                             patient={"passive": {"swivel_target": kind}})
    return [tone_target_row(episode, kind)]


def mirrored_envs(env_ids: tuple[str, ...]) -> tuple[str, ...]:
    """The env ids whose exercise mirrors the arms (where 002's transmission applies)."""
    import gymnasium as gym

    import bilateral_env  # noqa: F401  (registers the env ids)
    from bilateral_env.protocols import PROTOCOLS
    from bilateral_env.swivel import transmission_sign

    origin = np.zeros(3)
    return tuple(e for e in env_ids if transmission_sign(
        PROTOCOLS[gym.spec(e).kwargs["protocol"]].mirror_map(origin, origin).R) is not None)


def run_design(env_ids: tuple[str, ...], subjects: tuple[str, ...], seed: int, max_steps: int | None,
               workers: int, ray: str | None = None) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """The predictors' rows for every episode of the design, and the tone target's rows (start and
    transmitted) for the mirrored envs and the first TONE_SUBJECTS subjects; on ``workers`` processes or
    Ray (engine/workers.py)."""
    jobs = [("predict", env_id, subject, seed, max_steps) for env_id in env_ids for subject in subjects]
    jobs += [(target, env_id, subject, seed, max_steps) for env_id in mirrored_envs(env_ids)
             for subject in subjects[:TONE_SUBJECTS] for target in ("start", "transmitted")]
    results = run_jobs(_episode_job, [(job,) for job in jobs], workers, ray)
    rows = [row for rows in results for row in rows]
    return [r for r in rows if "predictor" in r], [r for r in rows if "swivel_target" in r]


# ----------------------------------------------------------------------------- the files
def csv_text(rows: list[dict[str, Any]], fields: tuple[str, ...] = CSV_FIELDS) -> str:
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=fields, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (f"{v:.4f}" if isinstance(v, float) else v) for k, v in row.items()})
    return out.getvalue()


def summary(rows: list[dict[str, Any]], where=lambda row: True) -> dict[str, dict[str, float]]:
    """Per predictor: median and quartiles over the episodes of the per-episode mean and SD (deg)."""
    out = {}
    for name in PREDICTORS:
        chosen = [r for r in rows if r["predictor"] == name and where(r)]
        if not chosen:
            continue
        mean_median, mean_q = median_iqr([r["mean_abs_error_deg"] for r in chosen])
        sd_median, sd_q = median_iqr([r["sd_abs_error_deg"] for r in chosen])
        out[name] = {"n": len(chosen), "mean_median": mean_median, "mean_q": mean_q, "sd_median": sd_median,
                     "sd_q": sd_q}
    return out


def figure_png(rows: list[dict[str, Any]]) -> bytes:
    """Histograms of the per-episode mean (left) and SD (right) of the absolute error, a row per
    predictor (002 Fig. 9's layout: (a)/(b) for I, (c)/(d) for II, ...)."""
    from matplotlib.figure import Figure

    names = [n for n in PREDICTORS if any(r["predictor"] == n for r in rows)]
    fig = Figure(figsize=(8.0, 1.8 * len(names) + 0.6), layout="constrained")
    axes = np.atleast_2d(fig.subplots(len(names), 2, squeeze=False))
    values = {key: np.array([r[key] for r in rows]) for key in ("mean_abs_error_deg", "sd_abs_error_deg")}
    for col, (key, label) in enumerate((("mean_abs_error_deg", "mean"), ("sd_abs_error_deg", "SD"))):
        bins = np.linspace(0.0, max(float(values[key].max()), 1e-3) * 1.02, 25)
        for row, name in enumerate(names):
            ax = axes[row, col]
            chosen = [r[key] for r in rows if r["predictor"] == name]
            ax.hist(chosen, bins=bins, color="C0" if col == 0 else "C1")
            ax.set_title(f"{name}: {label} of |error|, median {np.median(chosen):.2f} deg", fontsize="small")
            ax.set_ylabel("episodes")
        axes[-1, col].set_xlabel(f"per-episode {label} of the swivel prediction error (deg)")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def _table(stats: dict[str, dict[str, float]]) -> list[str]:
    lines = ["| predictor | episodes | mean of abs. error, deg: median (IQR) | SD of abs. error, deg: median (IQR) |",
             "|---|---|---|---|"]
    for name, s in stats.items():
        lines.append(f"| {name}: {PREDICTORS[name]} | {s['n']} | {s['mean_median']:.2f} ({s['mean_q'][0]:.2f}-"
                     f"{s['mean_q'][1]:.2f}) | {s['sd_median']:.2f} ({s['sd_q'][0]:.2f}-{s['sd_q'][1]:.2f}) |")
    return lines


def tone_section(tone_rows: list[dict[str, Any]]) -> list[str]:
    """The transmitted swivel offered as the affected arm's posture target (patient.yaml swivel_target)."""
    if not tone_rows:
        return []
    lines = ["## The transmitted swivel as the affected arm's tone target", "",
             "patient.yaml `passive.swivel_target: transmitted` makes the affected arm's swivel tone hold the "
             "mirrored unaffected arm's swivel instead of its own start value (default `start`; self-mimic keeps "
             "`start`). Mean |affected - T| over each episode (deg), median over the subjects "
             f"{', '.join(sorted({r['subject'] for r in tone_rows}))}:", "",
             "| env id | start: hand axis (the tone's) | transmitted: hand axis | start: wrist axis (002) | "
             "transmitted: wrist axis |", "|---|---|---|---|---|"]
    for env_id in sorted({r["env_id"] for r in tone_rows}):
        def median(target, key, e=env_id):
            return np.median([r[key] for r in tone_rows if r["env_id"] == e and r["swivel_target"] == target])
        cells = [median(target, f"gap_{axis}_axis_deg") for axis in ("hand", "wrist")
                 for target in ("start", "transmitted")]
        lines.append(f"| {env_id} | " + " | ".join(f"{c:.2f}" for c in cells) + " |")
    return [*lines, "", TONE_READING, ""]


TONE_READING = """\
The target is the unaffected arm's swivel at the same neural tick, held by the same weak tone (swivel_stiffness,
3 N m/rad) against the strapped hand, gravity and damping, so the affected arm follows it with a lag: the
transmission helps where the two arms' swivels drift apart on their own (the long arcs), and costs a little
where, held at mirrored start values, they would stay together anyway (a small square)."""


def report_text(rows: list[dict[str, Any]], tone_rows: list[dict[str, Any]], command: str, seconds: float) -> str:
    from benchmarks.reports.report import ordered_subjects

    envs = sorted({r["env_id"] for r in rows})
    subjects = ordered_subjects(r["subject"] for r in rows)
    measured = np.array([r["measured_sd_deg"] for r in rows if r["predictor"] == "hold"])
    lines = [
        "# Swivel-angle prediction (paper 002 2.4-2.5, Fig. 9) on the simulated patient",
        "",
        f"Reproduce: `{command}` ({seconds:.0f} s here). Design: {', '.join(envs)} x subjects "
        f"{', '.join(subjects)}, seed {rows[0]['seed']}, the fuzzy baseline; the affected (left) arm.",
        "",
        "Error = predicted minus measured swivel (002 eqs. 1-2: shoulder-wrist axis, a = [0, 0, -1]) at every "
        "100 ms control sample; per episode the mean and SD of its absolute value, as 002 Fig. 9 gives per "
        "trial. II and III start from the posture measured at the episode's start and search 0.5 deg per 10 ms "
        "in 0.1 deg steps on the wrist path interpolated linearly between the samples; I needs no "
        "initialisation. The measured swivel's own SD within an episode: median "
        f"{np.median(measured):.2f} deg (range {measured.min():.2f}-{measured.max():.2f}).",
        "",
        "## All episodes",
        "",
        *_table(summary(rows)),
        "",
        "## Where 002's transmission applies (the exercise mirrors the arms: passive, active, self-cooperative)",
        "",
        *_table(summary(rows, lambda r: r["transmission_applies"])),
        "",
        "## Per env id (median over subjects of the per-episode mean / SD, deg)",
        "",
        "| env id | " + " | ".join(PREDICTORS) + " |",
        "|---|" + "---|" * len(PREDICTORS),
    ]
    for env_id in envs:
        stats = summary(rows, lambda r, e=env_id: r["env_id"] == e)
        lines.append(f"| {env_id} | " + " | ".join(f"{s['mean_median']:.2f} / {s['sd_median']:.2f}"
                                                    for s in stats.values()) + " |")
    lines += ["", *tone_section(tone_rows), "## Beside 002 Fig. 9", "", *paper_comparison(summary(rows)), "",
              INTERPRETATION, "", "![distributions](swivel_errors.png)", ""]
    return "\n".join(lines)


def paper_comparison(stats: dict[str, dict[str, Any]]) -> list[str]:
    """This design's figures beside what 002's text says of Fig. 9 (it gives no numbers)."""
    lines = [
        "002's text gives no numbers for Fig. 9. The figure shows the distributions of the per-trial mean and SD "
        "of the prediction error over 2674 valid trials (of 2800) of healthy subjects' point-to-point reaches "
        "(100 Hz motion capture), and the text says only that (a) II beats I on both the mean and the SD, because "
        "II starts from the posture measured at the beginning of the movement while I uses no measurement, and "
        "(b) I with a virtual target estimated from the recent swivel measurements is slightly better than II. "
        "(b) is not reproduced here: 002 does not give that estimator. Criterion IV (minimum change in kinetic "
        "energy, eq. 55) is not in Fig. 9 and not evaluated here.",
        "",
        "002's claim (a) on this design (medians over episodes, deg):",
        "",
    ]
    for second in ("II", f"II/{TRIAL_SECONDS:g}s", "III", f"III/{TRIAL_SECONDS:g}s"):
        if second not in stats or "I" not in stats:
            continue
        parts = []
        for key, label in (("mean_median", "mean"), ("sd_median", "SD")):
            won = stats[second][key] < stats["I"][key]
            parts.append(f"{label} {stats[second][key]:.2f} vs {stats['I'][key]:.2f}: {'yes' if won else 'no'}")
        lines.append(f"- {second} beats I? " + "; ".join(parts))
    return lines


INTERPRETATION = f"""\
Reading the figures. The simulated patient's swivel is chosen by none of these criteria: its start posture
is the reset's IK toward a natural seated posture (physics.solve_arm_posture), and its tone then holds the
elbow's swivel about the shoulder-HAND axis at its start value (patient.py, swivel_stiffness) while the
robot moves the hand; the shoulder-wrist swivel measured here still turns with the arm's flexion.
- I predicts an absolute posture, the elbow on the plane of shoulder, wrist and mouth; its error is mostly
  a constant offset (the CSV's signed mean), the distance between that posture and the patient's, and its
  SD is small because both move smoothly with the wrist.
- II and III start from the measured posture and have no pull back toward it: each step's choice carries
  the error of the last (III's 0.1 deg rounding accumulates, tests/test_swivel.py), so over the
  40-104 s episodes of repeated sweeps they drift, II by tens of degrees in the long passive and active
  episodes (its SD grows with the drift). 002's trials are single reaches: restarted from the measured
  posture every {TRIAL_SECONDS:g} s (II/{TRIAL_SECONDS:g}s, III/{TRIAL_SECONDS:g}s) they are the closer
  analogue of Fig. 9.
- T is the best by far where it applies: the two simulated arms are one model with mirrored start
  postures and, in the mirrored exercises, mirrored hand paths; what separates them is the affected arm's
  weakness, gravity support, spasticity and tremor. In self-mimic the map is a translation, so 002's
  transmission does not apply (shown for completeness).
- "hold" is near the truth in the small self-protocol square and far from it in the arc exercises."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, required=True, help="folder for report.md, the CSV and the figure")
    parser.add_argument("--quick", action="store_true",
                        help=f"a small design: {', '.join(QUICK_ENVS)} x {', '.join(QUICK_SUBJECTS)}, "
                             f"{QUICK_STEPS} steps each")
    parser.add_argument("--envs", nargs="+", default=None, help=f"env ids (default: {' '.join(DESIGN_ENVS)})")
    parser.add_argument("--subjects", nargs="+", default=None, help="subject ids (default: S1 ... S10)")
    parser.add_argument("--seed", type=int, default=0, help="episode seed (default: 0)")
    parser.add_argument("--max-steps", type=int, default=None, help="stop each episode after N steps")
    parser.add_argument("--workers", type=int, default=2, help="processes (default: 2)")
    add_ray_argument(parser)


def _command(args: argparse.Namespace) -> str:
    """The command line that reproduces this report."""
    parts = ["bilateral-bench swivel-report", f"--out {args.out}"]
    if args.quick:
        parts.append("--quick")
    for flag, value in (("--envs", args.envs), ("--subjects", args.subjects)):
        if value:
            parts.append(f"{flag} {' '.join(value)}")
    if args.seed:
        parts.append(f"--seed {args.seed}")
    if args.max_steps:
        parts.append(f"--max-steps {args.max_steps}")
    return " ".join(parts)


def main(args: argparse.Namespace) -> int:
    from engine.atomic import atomic_write_bytes

    envs = tuple(args.envs or (QUICK_ENVS if args.quick else DESIGN_ENVS))
    subjects = tuple(args.subjects or (QUICK_SUBJECTS if args.quick else DESIGN_SUBJECTS))
    max_steps = args.max_steps or (QUICK_STEPS if args.quick else None)
    if max_steps is not None and max_steps < 2:
        print(f"bilateral-bench swivel-report: --max-steps must be at least 2, got {max_steps}", file=sys.stderr)
        return 2
    start = time.perf_counter()
    rows, tone_rows = run_design(envs, subjects, args.seed, max_steps, args.workers, args.ray)
    seconds = time.perf_counter() - start
    command = _command(args)
    out = Path(args.out)
    atomic_write_bytes(out / "swivel_errors.csv", csv_text(rows).encode())
    atomic_write_bytes(out / "swivel_tone_target.csv", csv_text(tone_rows, TONE_FIELDS).encode())
    atomic_write_bytes(out / "swivel_errors.png", figure_png(rows))
    atomic_write_bytes(out / "report.md", report_text(rows, tone_rows, command, seconds).encode())
    for name, s in summary(rows).items():
        print(f"{name:>4}: mean {s['mean_median']:.2f} deg, SD {s['sd_median']:.2f} deg (median of {s['n']} episodes)")
    print(f"wrote {out / 'report.md'}")
    return 0
