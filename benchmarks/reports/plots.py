"""Figures of one episode's series (benchmarks.episodes.SERIES_KEYS) and of the sim-vs-paper comparison.

Each function returns a ``matplotlib.figure.Figure`` built without pyplot (no global state, no GUI
backend); :func:`save_figure` writes it as PNG. Positions are plotted in mm and angles in degrees, as
paper 000 reports them. Slave positions are the slave handle mapped into the master's frame, so that
master and slave lie on one another when the slave follows.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from bilateral_env.admittance import AdmittanceConfig
from bilateral_env.layout import AXES, ROLES
from bilateral_env.series import DEG_PER_RAD, MM_PER_M

SHOULDER_FLEXION, ELBOW_FLEXION = 0, 3  # columns of arm_q (bilateral_env.scene.ARM_JOINTS)
ARM_Q_ROW = {"unaffected": 0, "affected": 1}  # rows of arm_q: master side, slave side
TRAJECTORY_LINES = (("reference", "RT: reference trajectory", "k:"),
                    ("desired", "DT: desired trajectory, RT + dp master + dp slave (000 eq. 7)", "g-"),
                    ("master", "master handle", "b-"),
                    ("slave_mapped", "slave handle, mirrored onto the master's side", "r--"))
DESIRED_WITHOUT_REFERENCE = "DT: desired trajectory, start + dp master + dp slave (no RT in the self protocols)"
PATIENT_FRAME = "patient frame: origin between the shoulders, x forward, y to the patient's left, z up"
# An axis spans at least this: the sensors' few mm of noise, on an axis the exercise does not move
# along, would otherwise fill the panel and look like motion.
MIN_SPAN_MM = 20.0


def patient_label(subject: str, stage: int) -> str:
    return f"subject {subject}, Brunnstrom stage {stage}"


def _figure(rows: int, cols: int, height_per_row: float = 2.0, width: float = 9.0):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height_per_row * rows + 0.6), layout="constrained")
    return fig, np.atleast_2d(fig.subplots(rows, cols, sharex=True, squeeze=False))


def save_figure(fig, path: str | Path, dpi: int = 110) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path


def _episode_title(fig, title: str, subject: str, stage: int) -> None:
    fig.suptitle(f"{title}\n{patient_label(subject, stage)}")


def with_min_span(ax, values: np.ndarray, min_span: float) -> None:
    """Widen the axis' y-limits about the values' middle to ``min_span`` where they span less."""
    lo, hi = float(np.nanmin(values)), float(np.nanmax(values))
    if hi - lo < min_span:
        middle = (lo + hi) / 2
        ax.set_ylim(middle - min_span / 2, middle + min_span / 2)


def trajectories_figure(series: Mapping[str, Any], title: str, *, subject: str, stage: int):
    """Reference, desired, master and slave handle positions per axis over time (like 000 Figs. 7-10)."""
    fig, axes = _figure(3, 1, height_per_row=2.2)
    for row, axis_name in enumerate(AXES):
        ax = axes[row, 0]
        drawn = []
        for key, label, style in TRAJECTORY_LINES:
            if key in series:  # the self protocols have no reference
                if key == "desired" and "reference" not in series:
                    label = DESIRED_WITHOUT_REFERENCE
                drawn.append(series[key][:, row] * MM_PER_M)
                ax.plot(series["t"], drawn[-1], style, lw=1.0, label=label)
        with_min_span(ax, np.concatenate(drawn), MIN_SPAN_MM)
        ax.set_ylabel(f"{axis_name.upper()} (mm)")
    fig.legend(*axes[0, 0].get_legend_handles_labels(), loc="outside lower center", ncols=2, fontsize="small",
               title=PATIENT_FRAME, title_fontsize="small")
    axes[-1, 0].set_xlabel("time (s)")
    _episode_title(fig, title, subject, stage)
    return fig


def forces_figure(series: Mapping[str, Any], title: str, *, subject: str, stage: int):
    """The patient's force on each handle per axis, true and as measured (000 Figs. 8-10 force panels)."""
    fig, axes = _figure(3, 2, width=11.0)
    for col, arm in enumerate(ROLES):
        for row, axis_name in enumerate(AXES):
            ax = axes[row, col]
            ax.plot(series["t"], series["force"][:, col, row], "k-", lw=1.0, label="true")
            ax.plot(series["t"], series["force_measured"][:, col, row], "c--", lw=1.0, label="measured")
            ax.set_ylabel(f"F{axis_name} (N)")
        axes[0, col].set_title(f"{arm} handle")
        axes[-1, col].set_xlabel("time (s)")
    axes[0, 0].legend(loc="upper right", fontsize="small")
    _episode_title(fig, title, subject, stage)
    return fig


def gains_figure(series: Mapping[str, Any], title: str, *, subject: str, stage: int,
                 admittance: AdmittanceConfig | None = None):
    """Damping B and stiffness K of each arm and axis over time, the scheduler's output, beside the
    nominal B0, K0 (where each episode starts) and the action's range (configs/admittance.yaml).

    Log axes: the action maps geometrically onto the range, so equal steps of the action are equal
    distances. In the self protocols K is 0 throughout (no reference to spring back to) and is said so.
    """
    limits = admittance or AdmittanceConfig.load()
    gains = (("damping", "B", "N s/m", limits.damping_nominal, limits.damping_range),
             ("stiffness", "K", "N/m", limits.stiffness_nominal, limits.stiffness_range))
    fig, axes = _figure(2, 2, height_per_row=2.6, width=12.0)
    for col, arm in enumerate(ROLES):
        for row, (key, symbol, unit, nominal, (lo, hi)) in enumerate(gains):
            ax = axes[row, col]
            for k, axis_name in enumerate(AXES):
                ax.plot(series["t"], series[key][:, col, k], lw=1.0, label=axis_name)
            ax.set_ylabel(f"{symbol} ({unit})")
            if not np.any(series[key][:, col] > 0):
                ax.text(0.5, 0.75, f"{symbol} = 0: no effect without a reference (self protocols)",
                        transform=ax.transAxes, ha="center", va="center")
                continue
            ax.axhline(nominal, color="k", ls="--", lw=0.8, label=f"{symbol}0 = {nominal:g} (nominal, start)")
            ax.axhline(lo, color="0.5", ls=":", lw=1.0, label=f"action's range {lo:g}-{hi:g}")
            ax.axhline(hi, color="0.5", ls=":", lw=1.0)
            ax.set_yscale("log")
            ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize="x-small")
        axes[0, col].set_title(f"{arm} arm")
        axes[-1, col].set_xlabel("time (s)")
    _episode_title(fig, title, subject, stage)
    return fig


def cyclograms_figure(series_by_label: Mapping[str, Mapping[str, Any]], title: str):
    """Shoulder flexion vs elbow flexion of both patient arms, one panel per episode (004 Fig. 6).

    A diamond marks each arm's posture at the episode's start (t = 0), as in 004 Fig. 6; the legend
    says so. The labels name each panel's episode (its subject and stage).
    """
    from matplotlib.figure import Figure

    n = max(len(series_by_label), 1)
    cols = min(n, 3)
    rows = int(np.ceil(n / cols))
    fig = Figure(figsize=(4.4 * cols, 3.8 * rows + 0.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
    for ax, (label, series) in zip(axes, series_by_label.items()):
        for arm, row in ARM_Q_ROW.items():
            shoulder = series["arm_q"][:, row, SHOULDER_FLEXION] * DEG_PER_RAD
            elbow = series["arm_q"][:, row, ELBOW_FLEXION] * DEG_PER_RAD
            line, = ax.plot(shoulder, elbow, lw=1.0, label=f"{arm} arm")
            ax.plot(shoulder[0], elbow[0], "D", color=line.get_color())
        ax.plot([], [], "D", color="0.4", ls="none", label="start (t = 0 s)")
        ax.set_title(label, fontsize="small")
        ax.set_xlabel("shoulder flexion (deg)")
        ax.set_ylabel("elbow flexion (deg)")
        ax.legend(fontsize="small")
    for ax in axes[len(series_by_label):]:
        ax.set_visible(False)
    fig.suptitle(title)
    return fig


def sim_vs_paper_figure(sim_means: np.ndarray, paper_means: np.ndarray, labels: list[str], title: str):
    """Each mean's ratio simulated / paper on a log axis, one row per mean (its label and the paper's
    value on the row: no two labels can overlap), with the factor-2 band of the calibration target;
    a mean that was not run keeps its row, marked so."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import NullLocator

    sim_means, paper_means = np.asarray(sim_means, float), np.asarray(paper_means, float)
    finite = np.isfinite(sim_means) & np.isfinite(paper_means) & (sim_means > 0) & (paper_means > 0)
    ratio = np.where(finite, sim_means / np.where(finite, paper_means, 1.0), np.nan)
    rows = np.arange(len(labels))
    fig = Figure(figsize=(7.5, 0.24 * len(labels) + 1.8), layout="constrained")
    ax = fig.subplots()
    ax.axvspan(0.5, 2.0, color="0.9", label="within a factor 2")
    ax.axvline(1.0, color="k", lw=0.8)
    ax.scatter(ratio[finite], rows[finite], s=18, zorder=3, label="simulated / paper mean")
    ax.set_yticks(rows, [_comparison_label(label, sim, paper) for label, sim, paper in zip(labels, sim_means,
                                                                                            paper_means)],
                  fontsize="small")
    ax.set_ylim(len(labels) - 0.5, -0.5)   # the first mean at the top
    spread = ratio[finite] if finite.any() else np.array([1.0])
    lo, hi = min(0.25, spread.min() / 1.5), max(4.0, spread.max() * 1.5)
    ax.set(xscale="log", xlim=(lo, hi), xlabel="simulated mean / paper 000 mean")
    fig.suptitle(title)   # centred on the figure, not on the axes that the long row labels push right
    ticks = 2.0 ** np.arange(np.ceil(np.log2(lo)), np.floor(np.log2(hi)) + 1)   # factors of 2 about 1
    ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
    ax.xaxis.set_minor_locator(NullLocator())
    ax.legend(loc="lower right", fontsize="small")
    return fig


def _comparison_label(label: str, sim: float, paper: float) -> str:
    if not np.isfinite(paper):
        return f"{label} (not run)"
    return f"{label} (paper {paper:.2f} mm)" + ("" if np.isfinite(sim) and sim > 0 else "; no simulated mean")


def learning_curves_figure(curves: Mapping[str, Mapping[str, np.ndarray]], baseline_score: float,
                           baseline_label: str, title: str):
    """Mean training-episode score against timesteps, one line per run (a band of +-1 SD where given),
    and a baseline's score as a horizontal line. Each curve maps "timesteps", "mean_score", "sd_score"."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 4.0), layout="constrained")
    ax = fig.subplots()
    for label, curve in curves.items():
        steps, mean = np.asarray(curve["timesteps"], float), np.asarray(curve["mean_score"], float)
        line, = ax.plot(steps, mean, "-", marker=".", lw=1.2, label=label)
        sd = np.asarray(curve.get("sd_score", np.full_like(mean, np.nan)), float)
        if np.isfinite(sd).any():
            ax.fill_between(steps, mean - sd, mean + sd, color=line.get_color(), alpha=0.2, lw=0)
    if np.isfinite(baseline_score):
        ax.axhline(baseline_score, color="k", ls="--", lw=1.0, label=baseline_label)
    ax.set(xlabel="timesteps", ylabel="episode score", title=title)
    ax.legend(loc="lower right", fontsize="small")
    return fig


def benchmark_figure(scores: Mapping[str, Mapping[str, tuple[float, tuple[float, float]]]],
                     normalised: Mapping[str, bool], title: str):
    """Each policy's mean score with its CI bar, one panel per family (family -> policy -> (mean, (lo, hi))).

    A normalised family's panel marks 0 (the worse of limp and stiff) and 1 (the oracle); a family
    without a normaliser shows raw scores and says so on its axis.
    """
    from matplotlib.figure import Figure

    n = max(len(scores), 1)
    fig = Figure(figsize=(4.2 * n, 4.0), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, n, squeeze=False)).ravel()
    for ax, (family, by_policy) in zip(axes, scores.items()):
        names = list(by_policy)
        means = np.array([by_policy[p][0] for p in names], dtype=float)
        ci = np.array([by_policy[p][1] for p in names], dtype=float).reshape(-1, 2)
        x = np.arange(len(names))
        ax.errorbar(x, means, yerr=np.abs(np.stack([means - ci[:, 0], ci[:, 1] - means])), fmt="o", capsize=4)
        is_normalised = normalised.get(family, False)
        if is_normalised:
            for level in (0.0, 1.0):
                ax.axhline(level, color="0.6", ls="--", lw=0.8)
        ax.set_xticks(x, names, rotation=30, ha="right")
        ax.set(title=family, ylabel="normalised score" if is_normalised else "raw score (no normaliser)")
    fig.suptitle(title)
    return fig
