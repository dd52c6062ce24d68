"""SB3 callbacks of ``bilateral-bench train``: checkpoints at rollout boundaries, the learning curve and
a tqdm progress bar (SB3's own bar needs ``rich``, which this project does not depend on).

Imports Stable-Baselines3 at module level: import this module only from inside a training function.
"""

from __future__ import annotations

import csv
import io
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

# source: "training" (the training episodes of the bin) or "evaluation" (a run whose budget ended before
# any training episode did: one episode of the saved agent on a training patient, agents/train.py;
# mean_length says whether evaluation.max_steps cut it).
CURVE_COLUMNS = ("timesteps", "episodes", "mean_score", "sd_score", "mean_length", "source")


def curve_row(timesteps: int, episodes: list[tuple[float, int]], source: str) -> dict[str, Any]:
    """One learning-curve row from (score, length) pairs."""
    scores = np.array([s for s, _ in episodes])
    return {"timesteps": int(timesteps), "episodes": len(scores), "mean_score": float(scores.mean()),
            "sd_score": float(scores.std(ddof=1)) if len(scores) > 1 else math.nan,
            "mean_length": float(np.mean([n for _, n in episodes])), "source": source}


def curve_csv(rows: list[dict[str, Any]]) -> str:
    out = io.StringIO()
    writer = csv.DictWriter(out, CURVE_COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return out.getvalue()


@dataclass
class LearningCurve:
    """Training episodes' scores (Monitor's episode return = composite score) binned every ``every``
    timesteps. Episodes cut by a checkpoint boundary never complete and are not counted."""

    every: int
    rows: list[dict[str, float]] = field(default_factory=list)
    pending: list[tuple[float, int]] = field(default_factory=list)  # (score, length) since the last row

    def add_episode(self, score: float, length: int) -> None:
        self.pending.append((float(score), int(length)))

    def maybe_row(self, timesteps: int) -> None:
        last = self.rows[-1]["timesteps"] if self.rows else 0
        if timesteps - last < self.every or not self.pending:
            return
        self.rows.append(curve_row(timesteps, self.pending, "training"))
        self.pending = []

    def final_rows(self, timesteps: int) -> list[dict[str, Any]]:
        """The rows, and the episodes since the last one as a final, shorter bin at ``timesteps``. The
        curve itself keeps them pending, so that a resumed run bins as the uninterrupted one did."""
        return [*self.rows, curve_row(timesteps, self.pending, "training")] if self.pending else list(self.rows)

    def to_json(self) -> dict[str, Any]:
        return {"every": self.every, "rows": self.rows, "pending": self.pending}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> LearningCurve:
        return cls(int(data["every"]), list(data["rows"]), [tuple(p) for p in data["pending"]])



class TqdmProgress(BaseCallback):
    """Timesteps done / total, with tqdm; hidden when stderr is not a terminal (tqdm's disable=None)."""

    def __init__(self, total: int, initial: int, enabled: bool = True) -> None:
        super().__init__()
        self.total, self.initial, self.enabled = total, initial, enabled
        self.bar = None

    def _on_training_start(self) -> None:
        from tqdm.auto import tqdm

        self.bar = tqdm(total=self.total, initial=self.initial, unit="step", dynamic_ncols=True,
                        disable=None if self.enabled else True)

    def _on_step(self) -> bool:
        self.bar.update(self.num_timesteps - self.bar.n)  # tqdm itself limits the redraw rate
        return True

    def _on_training_end(self) -> None:
        self.bar.update(self.num_timesteps - self.bar.n)
        self.bar.close()


class BoundaryCallback(BaseCallback):
    """At every ``checkpoint_every`` timesteps, between an update and the next rollout: save a
    checkpoint, then start every env on a fresh, deterministically seeded episode.

    Saving *before* the re-seeded reset means a run resumed from the checkpoint does the same reset
    (``resumed=True`` forces it at the first rollout) and from there collects exactly what the
    uninterrupted run collected.
    """

    def __init__(self, checkpoint_every: int, curve: LearningCurve, save: Callable[[int], None],
                 boundary_reset: Callable[[int], None], start_timesteps: int, resumed: bool) -> None:
        super().__init__()
        self.checkpoint_every = checkpoint_every
        self.curve = curve
        self.save = save
        self.boundary_reset = boundary_reset
        self.start_timesteps = start_timesteps
        self.resumed = resumed
        self.last_saved = start_timesteps if resumed else -1

    def _on_rollout_start(self) -> None:
        t = self.num_timesteps
        at_boundary = t > 0 and t % self.checkpoint_every == 0
        if at_boundary and t != self.last_saved:
            self.save(t)
            self.last_saved = t
        if at_boundary or (self.resumed and t == self.start_timesteps):
            self.boundary_reset(t)

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            if "episode" in info:
                self.curve.add_episode(info["episode"]["r"], info["episode"]["l"])
        self.curve.maybe_row(self.num_timesteps)
        return True

    def _on_training_end(self) -> None:
        if self.num_timesteps != self.last_saved:
            self.save(self.num_timesteps)
            self.last_saved = self.num_timesteps


class WallClockLimit(BaseCallback):
    """Stops training once ``limit_s`` of wall time (``spent_s`` before this invocation included) is
    used, so a family's training fits its budget on a slower or busier machine; the run records it."""

    def __init__(self, limit_s: float, spent_s: float) -> None:
        super().__init__()
        self.deadline = time.perf_counter() + limit_s - spent_s
        self.stopped = False

    def _on_step(self) -> bool:
        self.stopped = time.perf_counter() > self.deadline
        return not self.stopped


class CriticWarmup(BaseCallback):
    """Only PPO's value function learns in the updates of the first ``steps`` timesteps (those whose
    rollout ends at or before it): the actor (its network, action head and log-std) is frozen, so a
    policy started from a distilled student (agents/train.py ``init_from``) is not moved by advantages
    of an untrained critic. A frozen parameter gets no gradient and Adam leaves it as it is. The state
    is a function of the timestep alone, so a resumed run freezes as the uninterrupted one did."""

    def __init__(self, steps: int) -> None:
        super().__init__()
        self.steps = int(steps)

    def actor_parameters(self) -> list[Any]:
        policy = self.model.policy
        return [*policy.mlp_extractor.policy_net.parameters(), *policy.action_net.parameters(), policy.log_std]

    def _set_frozen(self) -> None:
        frozen = self.model.num_timesteps <= self.steps
        for parameter in self.actor_parameters():
            parameter.requires_grad_(not frozen)

    def _on_training_start(self) -> None:
        if self.steps:
            self._set_frozen()

    def _on_rollout_end(self) -> None:   # before the update of the rollout just collected
        if self.steps:
            self._set_frozen()

    def _on_step(self) -> bool:
        return True
