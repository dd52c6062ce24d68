"""``bilateral-bench training-modes``: paper 002's unilateral vs bilateral training, and its 12-session programme.

    bilateral-bench training-modes --out DIR [--quick] [--subject S5 --stage 5] [--workers 2] [--ray [ADDRESS]]

Two designs, every episode under the fuzzy baseline on the adaptive patient (``-v1`` ids), the active
protocol's flexion/extension (the patient moves; in the passive protocol the robot would move both arms
the same way in either mode):

1. **Modes** (002 section 3, Figs. 21-23): subjects S1-S10 (``--quick``: S1, S5) at stage 6, seed 0,
   each in bilateral and in unilateral training (bilateral_env/training_modes.py), paired by subject.
2. **Programme** (002 2.3.3-2.3.4): a patient (``--subject``, ``--stage``; default S5 at stage 5)
   through sessions 1-12 (coupling and gravity support falling by 10 % per session), in both modes (in
   unilateral training only the support changes); session k uses seed k (``--quick``: 1, 6, 12).

Per episode, of the affected (paretic) arm, as 002 compares only the paretic arms: range of motion of
each joint (deg, max - min), peak hand speed (m/s), 002 eq. 63 intensity (velocity, deg/s) and eq. 62
joint proportions, and safety stops (not the score: unilateral training scores the affected hand only,
so the two modes' scores are not like for like). A thin command over the experiment engine
(engine/experiment.py: resumable per-episode files, process pool or Ray); written under ``--out``: ``episodes/``,
``modes.csv``, ``programme.csv``, ``report.md`` and ``figures/*.png``, each atomically.
"""

from __future__ import annotations

import argparse
import dataclasses
import io
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from benchmarks import episodes, runner
from bilateral_env.scene import ARM_JOINTS
from bilateral_env.training_modes import MODES, N_SESSIONS, TrainingSetup
from engine.atomic import atomic_write_bytes, check_output_dir
from engine.experiment import Experiment, cached_policy, document_bytes, field_reader, run_experiment
from engine.scaleout import add_ray_argument
from engine.stats import mean_sd, paired_test

ENV_ID = "BilateralActive-v1"
POLICY = "fuzzy"
MODES_STAGE, PROGRAMME_SUBJECT, PROGRAMME_STAGE = 6, "S5", 5
QUICK_SUBJECTS, QUICK_SESSIONS = ("S1", "S5"), (1, 6, 12)
ELBOW = ARM_JOINTS.index("elbow")     # 002's joint 4
SHOULDER_FLEXION = ARM_JOINTS.index("sh_flex")
MEASURES = {  # column -> what it is (the affected arm)
    f"affected_rom_deg_q{SHOULDER_FLEXION}": "shoulder flexion range of motion, deg",
    f"affected_rom_deg_q{ELBOW}": "elbow range of motion, deg",
    "affected_speed_peak_m_s": "peak hand speed, m/s",
    "affected_vel_intensity_deg_s": "intensity (002 eq. 63, velocity), deg/s",
    f"affected_vel_proportion_q{ELBOW}": "elbow share of movement (002 eq. 62)",
}  # not the score: unilateral training weighs the affected hand only (training.handle_weights), so the
# two modes' scores are not like for like


@dataclass(frozen=True)
class ModeEpisode:
    """Everything that determines one episode's result (the files it reads enter its key separately)."""

    design: str              # "modes" or "programme"
    env_id: str
    policy: str
    mode: str
    subject: str
    stage: int
    seed: int
    session: int | None      # None: no programme (coupling 1, no system support)


def design_episodes(quick: bool, subject: str = PROGRAMME_SUBJECT,
                    stage: int = PROGRAMME_STAGE) -> list[ModeEpisode]:
    """The modes design, then the programme's for ``subject`` at ``stage``."""
    subjects = QUICK_SUBJECTS if quick else runner.ALL_SUBJECTS
    sessions = QUICK_SESSIONS if quick else tuple(range(1, N_SESSIONS + 1))
    modes = [ModeEpisode("modes", ENV_ID, POLICY, m, s, MODES_STAGE, 0, None) for s in subjects for m in MODES]
    programme = [ModeEpisode("programme", ENV_ID, POLICY, m, subject, stage, k, k) for m in MODES for k in sessions]
    return modes + programme


def run_episode_files(key: str, config: ModeEpisode) -> dict[str, bytes]:
    """Run one episode under fuzzy; its result file. Top-level, for pool workers and Ray tasks."""
    from bilateral_env.metrics import episode_metrics

    start = time.perf_counter()
    kwargs = {"subject": config.subject, "stage": config.stage, "mode": config.mode}
    if config.session is not None:
        kwargs["session"] = config.session
    record, _, scores = episodes.run_episode(config.env_id, cached_policy(config.policy, ""), config.seed, **kwargs)
    return {f"episodes/{key}.json": document_bytes(key, config, metrics=episode_metrics(record) | scores,
                                                   wall_s=time.perf_counter() - start)}


def episode_row(key: str, config: ModeEpisode, document: dict[str, Any]) -> dict[str, Any]:
    """The frame's row: the episode's design, its programme's coupling and support, its metrics."""
    setup = TrainingSetup.validated(config.mode, None, None, config.session, has_reference=True)
    return {**dataclasses.asdict(config), "hash": key, "coupling": setup.coupling,
            "gravity_support": setup.gravity_support, **document["metrics"]}


TRAINING_MODES = Experiment(run_episode_files, field_reader("metrics"), episode_row)


# ------------------------------------------------------------------------------------- the report

def subject_list(frame) -> str:
    """The frame's subjects in their number order (S1, S2, ..., S10)."""
    from benchmarks.reports.report import ordered_subjects

    return ", ".join(ordered_subjects(frame["subject"]))


def modes_table(modes) -> list[dict[str, Any]]:
    """Per measure: mean and SD per mode over subjects, and the paired bilateral - unilateral test."""
    wide = modes.pivot(index="subject", columns="mode")
    table = []
    for column, label in MEASURES.items():
        bilateral, unilateral = wide[(column, "bilateral")], wide[(column, "unilateral")]
        test = paired_test(bilateral.to_numpy(), unilateral.to_numpy())
        table.append({"measure": label, "bilateral": mean_sd(bilateral), "unilateral": mean_sd(unilateral),
                      "difference": test.mean_difference, "wilcoxon_p": test.wilcoxon_p, "n": test.n_pairs})
    return table


def _figure_png(fig) -> bytes:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return buffer.getvalue()


def modes_figure(modes) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    columns = list(MEASURES)[:4]
    fig, axes = plt.subplots(1, len(columns) + 1, figsize=(16, 3.6))
    for ax, column in zip(axes, columns):
        for x, mode in enumerate(MODES):
            values = modes.loc[modes["mode"] == mode].sort_values("subject")[column]
            ax.bar(x, values.mean(), color=("tab:blue", "tab:orange")[x], alpha=0.5, label=mode)
            ax.plot([x] * len(values), values, "k.", ms=4)
        for _, pair in modes.pivot(index="subject", columns="mode")[column].iterrows():
            ax.plot([0, 1], [pair["bilateral"], pair["unilateral"]], color="0.6", lw=0.6)
        ax.set_xticks([0, 1], MODES)
        ax.set_title(MEASURES[column], fontsize=9)
    proportions = [f"affected_vel_proportion_q{j}" for j in range(len(ARM_JOINTS))]
    bottom = {mode: 0.0 for mode in MODES}
    for j, column in enumerate(proportions):
        heights = [modes.loc[modes["mode"] == m, column].mean() for m in MODES]
        axes[-1].bar([0, 1], heights, bottom=[bottom[m] for m in MODES], label=ARM_JOINTS[j])
        for m, h in zip(MODES, heights):
            bottom[m] += h
    axes[-1].set_xticks([0, 1], MODES)
    axes[-1].set_title("joint proportions (002 eq. 62, velocity)", fontsize=9)
    axes[-1].legend(fontsize=6, loc="upper right")
    fig.suptitle(f"Affected arm, unilateral vs bilateral: {ENV_ID}, stage {MODES_STAGE}, fuzzy, "
                 f"subjects {subject_list(modes)} (dots: subjects)", fontsize=10)
    fig.tight_layout()
    return _figure_png(fig)


def programme_figure(programme) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [("coupling", "coupling c"), ("gravity_support", "gravity support s"), *list(MEASURES.items())[:4]]
    fig, axes = plt.subplots(1, len(panels), figsize=(18, 3.4))
    for ax, (column, label) in zip(axes, panels):
        for mode in MODES:
            rows = programme.loc[programme["mode"] == mode].sort_values("session")
            ax.plot(rows["session"], rows[column], "o-", ms=3, label=mode)
        ax.set_xlabel("session")
        ax.set_title(label, fontsize=9)
        ax.legend(fontsize=7)
    first = programme.iloc[0]
    fig.suptitle(f"002's programme: {first['subject']}, stage {first['stage']}, {ENV_ID}, fuzzy "
                 "(coupling and support -10 % per session)", fontsize=10)
    fig.tight_layout()
    return _figure_png(fig)


def report_markdown(modes, programme, table, run_note: str, quick: bool) -> str:
    lines = [
        "# Paper 002's training modes on the UR10/UR5 system",
        "",
        f"Generated by `bilateral-bench training-modes{' --quick' if quick else ''}` ({run_note}). Fuzzy "
        f"baseline, `{ENV_ID}` (adaptive patient, active flexion/extension). The affected (paretic) arm's "
        "measures, as 002 section 3 compares only the paretic arms.",
        "",
        f"## Unilateral vs bilateral (stage {MODES_STAGE}, subjects {subject_list(modes)},"
        " seed 0)",
        "",
        "Paired by subject: mean (SD) per mode; difference bilateral - unilateral with its two-sided Wilcoxon "
        "signed-rank p (below n = 6 pairs no p < 0.05 is possible).",
        "",
        "| measure | bilateral | unilateral | difference | Wilcoxon p | n |",
        "|---|---|---|---|---|---|",
    ]
    for row in table:
        b, u = row["bilateral"], row["unilateral"]
        lines.append(f"| {row['measure']} | {b[0]:.3g} ({b[1]:.2g}) | {u[0]:.3g} ({u[1]:.2g}) | "
                     f"{row['difference']:+.3g} | {row['wilcoxon_p']:.3g} | {row['n']} |")
    stops = modes.groupby("mode")["safety_stops"].sum().to_dict()
    lines += [
        "",
        f"Safety stops: {', '.join(f'{m} {int(stops.get(m, 0))}' for m in MODES)}.",
        "",
        "002's findings beside it (section 3.2.2 and 4.2): bilateral training gave a larger range of motion "
        "and higher movement velocities; its mean intensity (eq. 63) was 25 % higher than unilateral "
        "training's (p < 0.001), with a higher proportion of movement at the elbow (joint 4). The table above "
        "is what the simulation shows, whichever way it falls.",
        "",
        "![modes](figures/modes.png)",
        "",
        f"## The 12-session programme ({programme.iloc[0]['subject']}, stage {programme.iloc[0]['stage']}; "
        "session k: seed k)",
        "",
        "| mode | session | coupling | support | " + " | ".join(MEASURES.values()) + " | stops |",
        "|---|---|---|---|" + "---|" * len(MEASURES) + "---|",
    ]
    for _, row in programme.sort_values(["mode", "session"]).iterrows():
        values = " | ".join(f"{row[c]:.3g}" for c in MEASURES)
        lines.append(f"| {row['mode']} | {int(row['session'])} | {row['coupling']:.1f} | "
                     f"{row['gravity_support']:.1f} | {values} | {int(row['safety_stops'])} |")
    lines += ["", "![programme](figures/programme.png)", ""]
    return "\n".join(lines)


def write_outputs(frame, out_dir: Path, wall_s: float, quick: bool) -> Path:
    run_note = (f"{len(frame)} episodes, {frame.attrs['episodes_run']} run and {frame.attrs['episodes_reused']} "
                f"reused, in {wall_s:.0f} s")
    modes, programme = frame[frame["design"] == "modes"], frame[frame["design"] == "programme"]
    atomic_write_bytes(out_dir / "modes.csv", modes.to_csv(index=False).encode())
    atomic_write_bytes(out_dir / "programme.csv", programme.to_csv(index=False).encode())
    atomic_write_bytes(out_dir / "figures" / "modes.png", modes_figure(modes))
    atomic_write_bytes(out_dir / "figures" / "programme.png", programme_figure(programme))
    report = out_dir / "report.md"
    atomic_write_bytes(report, report_markdown(modes, programme, modes_table(modes), run_note, quick).encode())
    return report


def training_modes(out_dir: str | Path, quick: bool = False, workers: int = 2, progress: bool = True,
                   ray: str | None = None, subject: str = PROGRAMME_SUBJECT, stage: int = PROGRAMME_STAGE) -> Path:
    start = time.perf_counter()
    out_dir = Path(out_dir)
    runner.validate_design(runner.Design(subjects=(subject,), stage=stage))
    frame = run_experiment(TRAINING_MODES, design_episodes(quick, subject, stage), out_dir, workers, progress, ray)
    return write_outputs(frame, out_dir, time.perf_counter() - start, quick)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, help="results folder (resumed if it holds a run)")
    parser.add_argument("--quick", action="store_true", help="subjects S1, S5; sessions 1, 6, 12")
    parser.add_argument("--subject", default=PROGRAMME_SUBJECT, help=f"the programme's patient (default "
                        f"{PROGRAMME_SUBJECT})")
    parser.add_argument("--stage", type=int, default=PROGRAMME_STAGE, help=f"its Brunnstrom stage (default "
                        f"{PROGRAMME_STAGE})")
    parser.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_ray_argument(parser)


def main(args: argparse.Namespace) -> int:
    if args.workers < 1:
        print("bilateral-bench training-modes: error: --workers must be at least 1", file=sys.stderr)
        return 2
    report = training_modes(check_output_dir(args.out, "--out"), args.quick, args.workers, not args.no_progress,
                            args.ray, args.subject, args.stage)
    print(f"report -> {report}")
    return 0
