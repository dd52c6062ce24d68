"""The one rollout loop, used by every caller.

Evaluation (benchmarks/episodes.py, the runner), training's held-out evaluation (agents/evaluation.py),
recording (benchmarks/recording.py) and the recording benchmark (benchmarks/perf/recording.py) all run
episodes through :func:`rollout`, as SB3's ``evaluate_policy`` serves both scripts and ``EvalCallback``.
Policies come from :func:`engine.policies.load_policy`: a registered name or a trained agent's ``.zip``.

:func:`episode_scores` is the one metric path of the scores: every command's ``score``, ``score_<term>``
and ``metric_<term>_<unit>`` are the env's own per-step decomposition (``info["reward_<term>"]``, whose
sum is the reward, and ``info["metric_<term>_<unit>"]``), summed or averaged over the steps run. That is
what RL optimises, it needs no stored series, and it is the same number for a benchmark episode and an
evaluation; bilateral_env.metrics.series_score recomputes it from a saved series as a cross-check.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, NamedTuple, Protocol

import numpy as np

METRIC_PREFIX = "metric_"


class Policy(Protocol):
    """The ``predict`` of a loaded Stable-Baselines3 model, which the baselines and agents share."""

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]: ...


class Rollout(NamedTuple):
    """One episode under a policy: the post-step ``info`` of every step and what the policy did."""

    infos: list[dict[str, Any]]
    actions: np.ndarray          # (steps, ACTION_SIZE) float64, the actions as the policy returned them
    rewards: np.ndarray          # (steps,) the env's rewards
    score: float                 # their sum, added step by step: the episode's composite score
    steps: int
    safety_stop: str | None      # the watchdog's reason if it ended the episode
    protocol: str


StepCallback = Callable[[int, dict[str, Any]], None]


def rollout(env: Any, policy: Policy, seed: int, *, max_steps: int | None = None,
            on_step: StepCallback | None = None) -> Rollout:
    """Reset ``env`` with ``seed`` and step it with ``policy``'s deterministic actions to the episode's end.

    ``max_steps`` stops earlier (not a truncation: the env is not told). ``on_step(k, info)`` is called
    with ``k = 0`` and the reset's info after the reset, then with ``k`` and the post-step info after
    the k-th step: the hook for rendering frames. A privileged policy (``policy.privileged`` true, the
    benchmark's oracle) reads the patient's ground truth: ``policy.observe(info)`` is called with the
    reset's info and with each step's info, before the next ``predict``.
    """
    observe = policy.observe if getattr(policy, "privileged", False) else None
    obs, info = env.reset(seed=seed)
    if observe is not None:
        observe(info)
    if on_step is not None:
        on_step(0, info)
    state, episode_start = None, np.ones(1, dtype=bool)
    infos, actions, rewards = [], [], []
    score, terminated = 0.0, False
    while max_steps is None or len(infos) < max_steps:
        action, state = policy.predict(obs, state=state, episode_start=episode_start, deterministic=True)
        episode_start = np.zeros(1, dtype=bool)
        obs, reward, terminated, truncated, info = env.step(action)
        score += float(reward)
        infos.append(info)
        actions.append(np.asarray(action, dtype=np.float64).copy())
        rewards.append(reward)
        if observe is not None:
            observe(info)
        if on_step is not None:
            on_step(len(infos), info)
        if terminated or truncated:
            break
    stop = infos[-1]["safety_stop"] if terminated else None
    return Rollout(infos, np.array(actions), np.array(rewards, dtype=np.float64), score, len(infos), stop,
                   env.unwrapped.protocol.name)


def rollout_by_id(env_id: str, policy: Policy, seed: int, *, max_steps: int | None = None,
                  **env_kwargs: Any) -> Rollout:
    """:func:`rollout` on a fresh ``gym.make(env_id, **env_kwargs)``, closed afterwards; a policy that reads
    another observation version than v1 (its ``observation``, a distilled student's) gets the env's
    ``observation=`` set to it."""
    import gymnasium as gym

    import bilateral_env  # noqa: F401  (registers the env ids)

    observation = getattr(policy, "observation", "v1")
    if observation != "v1":
        env_kwargs = {"observation": observation, **env_kwargs}
    env = gym.make(env_id, **env_kwargs)
    try:
        return rollout(env, policy, seed, max_steps=max_steps)
    finally:
        env.close()


def metric_means(infos: Sequence[Mapping[str, Any]]) -> dict[str, float]:
    """Each ``metric_<name>`` info key, by ``<name>``, averaged over the steps whose info holds it."""
    names = sorted({key for info in infos for key in info if key.startswith(METRIC_PREFIX)})
    return {key.removeprefix(METRIC_PREFIX): float(np.mean([float(info[key]) for info in infos if key in info]))
            for key in names}


def episode_scores(episode: Rollout) -> dict[str, float]:
    """The episode's ``metric_*`` means (in the info's order), its score and the score's terms (sums of
    ``info["reward_<term>"]``)."""
    from bilateral_env.score import TERMS

    means = metric_means(episode.infos)
    in_info_order = {key: means[key.removeprefix(METRIC_PREFIX)]
                     for key in episode.infos[-1] if key.startswith(METRIC_PREFIX)}
    terms = {f"score_{t}": float(np.sum([info[f"reward_{t}"] for info in episode.infos])) for t in TERMS}
    return {**in_info_order, "score": float(episode.score), **terms}
