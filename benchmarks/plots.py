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

from bilateral_env.layout import AXES, ROLES
from bilateral_env.metrics import DEG_PER_RAD, MM_PER_M

SHOULDER_FLEXION, ELBOW_FLEXION = 0, 3  # columns of arm_q (bilateral_env.scene.ARM_JOINTS)
ARM_Q_ROW = {"unaffected": 0, "affected": 1}  # rows of arm_q: master side, slave side
TRAJECTORY_LINES = (("reference", "reference RT", "k:"), ("desired", "desired DT", "g-"),
                    ("master", "master", "b-"), ("slave_mapped", "slave (mapped)", "r--"))


def _figure(rows: int, cols: int, height_per_row: float = 2.0, width: float = 9.0):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height_per_row * rows + 0.6), layout="constrained")
    return fig, np.atleast_2d(fig.subplots(rows, cols, sharex=True, squeeze=False))


def save_figure(fig, path: str | Path, dpi: int = 110) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path


def trajectories_figure(series: Mapping[str, Any], title: str):
    """Reference, desired, master and slave handle positions per axis over time (like 000 Figs. 7-10)."""
    fig, axes = _figure(3, 1)
    for row, axis_name in enumerate(AXES):
        ax = axes[row, 0]
        for key, label, style in TRAJECTORY_LINES:
            if key in series:  # the self protocols have no reference
                ax.plot(series["t"], series[key][:, row] * MM_PER_M, style, lw=1.0, label=label)
        ax.set_ylabel(f"{axis_name.upper()} (mm)")
    axes[0, 0].legend(loc="upper right", fontsize="small", ncols=4)
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle(title)
    return fig


def forces_figure(series: Mapping[str, Any], title: str):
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
    fig.suptitle(title)
    return fig


def gains_figure(series: Mapping[str, Any], title: str):
    """Damping B and stiffness K of each arm and axis over time: the scheduler's output."""
    fig, axes = _figure(2, 2, height_per_row=2.4, width=11.0)
    for col, arm in enumerate(ROLES):
        for row, (key, unit) in enumerate((("damping", "B (N s/m)"), ("stiffness", "K (N/m)"))):
            ax = axes[row, col]
            for k, axis_name in enumerate(AXES):
                ax.plot(series["t"], series[key][:, col, k], lw=1.0, label=axis_name)
            ax.set_ylabel(unit)
        axes[0, col].set_title(f"{arm} arm")
        axes[-1, col].set_xlabel("time (s)")
    axes[0, 0].legend(loc="upper right", fontsize="small", ncols=3)
    fig.suptitle(title)
    return fig


def cyclograms_figure(series_by_label: Mapping[str, Mapping[str, Any]], title: str):
    """Shoulder flexion vs elbow flexion of both patient arms, one panel per episode (004 Fig. 6).

    A diamond marks the movement's start, as in 004 Fig. 6.
    """
    from matplotlib.figure import Figure

    n = max(len(series_by_label), 1)
    cols = min(n, 3)
    rows = int(np.ceil(n / cols))
    fig = Figure(figsize=(4.0 * cols, 3.6 * rows + 0.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
    for ax, (label, series) in zip(axes, series_by_label.items()):
        for arm, row in ARM_Q_ROW.items():
            shoulder = series["arm_q"][:, row, SHOULDER_FLEXION] * DEG_PER_RAD
            elbow = series["arm_q"][:, row, ELBOW_FLEXION] * DEG_PER_RAD
            line, = ax.plot(shoulder, elbow, lw=1.0, label=arm)
            ax.plot(shoulder[0], elbow[0], "D", color=line.get_color())
        ax.set_title(label, fontsize="medium")
        ax.set_xlabel("shoulder flexion (deg)")
        ax.set_ylabel("elbow flexion (deg)")
        ax.legend(fontsize="small")
    for ax in axes[len(series_by_label):]:
        ax.set_visible(False)
    fig.suptitle(title)
    return fig


def sim_vs_paper_figure(sim_means: np.ndarray, paper_means: np.ndarray, labels: list[str], title: str):
    """Simulated against paper means on log axes, with the factor-2 band of the calibration target."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.0, 6.0), layout="constrained")
    ax = fig.subplots()
    sim_means, paper_means = np.asarray(sim_means, float), np.asarray(paper_means, float)
    finite = np.isfinite(sim_means) & np.isfinite(paper_means) & (sim_means > 0) & (paper_means > 0)
    values = np.concatenate([sim_means[finite], paper_means[finite]])
    lo, hi = (values.min() / 3, values.max() * 3) if values.size else (0.1, 100.0)
    line = np.array([lo, hi])
    ax.fill_between(line, line / 2, line * 2, color="0.9", label="within a factor 2")
    ax.plot(line, line, "k-", lw=0.8)
    ax.scatter(paper_means[finite], sim_means[finite], s=18, zorder=3)
    for x, y, label in zip(paper_means[finite], sim_means[finite], np.asarray(labels)[finite]):
        ax.annotate(label, (x, y), fontsize=6, xytext=(2, 2), textcoords="offset points")
    ax.set(xscale="log", yscale="log", xlim=(lo, hi), ylim=(lo, hi), xlabel="paper 000 mean (mm)",
           ylabel="simulated mean (mm)", title=title)
    ax.legend(loc="upper left", fontsize="small")
    return fig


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
