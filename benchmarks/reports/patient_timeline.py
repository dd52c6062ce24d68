"""What the spastic patient did in one example episode, beside each reference's gains (issue 20, item 4).

Per family, the benchmark report of the v2 patient shows one held-out episode (the design's first
subject, stage 5, first seed, the family's first env id) under each reference policy: on one time axis
the affected arm's states (the stretch reflex's catches, clonus, spasms, the end range, slacking) as the
oracle reads them, the slave's handle force against the comfort force, and the slave's gains (U_B,
U_K, mean over the axes) of each policy; so a reader sees where a constant pays and the oracle does not.
"""

from __future__ import annotations

import io
from collections.abc import Sequence

import numpy as np

from bilateral_env.layout import gains_from_action
from engine.policies import load_policy
from engine.rollout import rollout_by_id

TIMELINE_POLICIES = ("stiff", "best_fixed", "oracle", "limp")
STATE_ROWS = (("reflex", "catch / reflex"), ("clonus", "clonus"), ("spasm", "spasm"), ("end_range", "end range"),
              ("slack", "slacking"))
ACTIVE_LEVEL = 0.2   # a state is marked where its feature (controllers.references.state_features) exceeds this


def example_episodes(env_id: str, subject: str, stage: int, seed: int, family: str,
                     policies: Sequence[str] = TIMELINE_POLICIES,
                     max_steps: int | None = None) -> dict[str, dict[str, np.ndarray]]:
    """Each policy's series of the example episode: time, the affected arm's state features, the slave's
    force and gains, and the stop reason."""
    from controllers.references import state_features

    out = {}
    for name in policies:
        episode = rollout_by_id(env_id, load_policy(name, family, "v2"), seed, max_steps=max_steps, subject=subject,
                                stage=stage)
        infos = episode.infos
        features = np.array([state_features(i)[1] for i in infos])
        u_b, u_k = gains_from_action(episode.actions)
        out[name] = {"t": np.array([i["time"] for i in infos]), "features": features,
                     "clonus": np.array([bool(i["clonus"][1]) for i in infos]),
                     "force": np.array([np.linalg.norm(i["force"][1]) for i in infos]),
                     "u_b": u_b[:, 1].mean(axis=1), "u_k": u_k[:, 1].mean(axis=1),
                     "stop": episode.safety_stop or "", "score": episode.score}
    return out


def _state_masks(series: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    f = series["features"]
    return {"reflex": f[:, 1] > ACTIVE_LEVEL, "clonus": series["clonus"], "spasm": f[:, 0] > ACTIVE_LEVEL,
            "end_range": f[:, 2] > ACTIVE_LEVEL, "slack": f[:, 3] > ACTIVE_LEVEL}


def timeline_figure(family: str, title: str, runs: dict[str, dict[str, np.ndarray]], comfort_n: float) -> bytes:
    """PNG: the oracle's view of the patient (state bands), the slave's force and each policy's slave gains."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, figsize=(11, 8.5), sharex=True, gridspec_kw={"height_ratios": [1.2, 1.4, 1, 1]})
    reference = runs.get("oracle") or next(iter(runs.values()))
    masks = _state_masks(reference)
    for row, (key, label) in enumerate(STATE_ROWS):
        t, on = reference["t"], masks[key]
        axes[0].fill_between(t, row - 0.4, row + 0.4, where=on, step="mid", alpha=0.7, label=label)
    axes[0].set_yticks(range(len(STATE_ROWS)), [label for _, label in STATE_ROWS])
    axes[0].set_title(f"{family}: {title} (states as the oracle saw them)")
    for name, series in runs.items():
        stop = f" (stopped: {series['stop'].split(' (')[0]})" if series["stop"] else ""
        axes[1].plot(series["t"], series["force"], label=f"{name}: score {series['score']:.3f}{stop}", lw=1)
        axes[2].plot(series["t"], series["u_b"], lw=1)
        axes[3].plot(series["t"], series["u_k"], lw=1)
    axes[1].axhline(comfort_n, color="k", ls="--", lw=0.8, label=f"comfort {comfort_n:.0f} N")
    axes[1].set_ylabel("slave force (N)")
    axes[1].legend(fontsize=7, loc="upper right")
    axes[2].set_ylabel("slave U_B")
    axes[3].set_ylabel("slave U_K")
    axes[3].set_xlabel("time (s)")
    for ax in axes[2:]:
        ax.set_ylim(-1.05, 1.05)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    plt.close(fig)
    return buffer.getvalue()


def state_summary(runs: dict[str, dict[str, np.ndarray]]) -> str:
    """One Markdown line per policy: share of the episode in each state, force above comfort, the stop."""
    lines = ["| policy | score | catch / reflex | clonus | spasm | end range | slacking | stop |",
             "|---|---|---|---|---|---|---|---|"]
    for name, series in runs.items():
        masks = _state_masks(series)
        shares = [f"{100 * masks[key].mean():.0f} %" for key, _ in STATE_ROWS]
        lines.append(f"| {name} | {series['score']:.3f} | " + " | ".join(shares) + f" | {series['stop'] or '-'} |")
    return "\n".join(lines)
