"""The training population: a new simulated patient every episode.

:class:`PopulationEnv` draws, at each reset, an env id of the family, a subject, a Brunnstrom stage and
patient-model parameters within the ranges of :class:`agents.config.PopulationConfig`, re-creates the
inner env for that patient (about 30 ms, once per episode of 56-104 s simulated) and resets it with a
seed drawn from the wrapper's own generator. Same wrapper seed, same sequence of patients and episodes.

:func:`out_of_range_variants` gives patients outside the training ranges, for evaluation only.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding

from bilateral_env.patient import PatientConfig

from .config import PopulationConfig

SEED_BOUND = 2**31 - 1


@dataclass(frozen=True)
class PatientVariant:
    """One simulated patient: the ``gym.make`` keyword arguments that select it."""

    subject: str
    stage: int
    patient: dict[str, Any] = field(default_factory=dict)  # overrides of configs/patient.yaml
    name: str = ""

    def env_kwargs(self) -> dict[str, Any]:
        return {"subject": self.subject, "stage": self.stage, "patient": copy.deepcopy(self.patient)}


def patient_overrides(base: PatientConfig, reaction_delay: float, max_force_scale: float,
                      noise_std_scale: float, sensor_bias: Sequence[float] | None = None) -> dict[str, Any]:
    """configs/patient.yaml overrides for the sampled parameters (scales relative to ``base``; the sensor
    bias offset in N, only where one was drawn)."""
    sensor = {"noise_std": float(base.sensor.noise_std * noise_std_scale)}
    if sensor_bias is not None:
        sensor["bias_offset"] = [float(b) for b in sensor_bias]
    return {"reaction_delay": float(reaction_delay),
            "voluntary": {"max_force": float(base.voluntary.max_force * max_force_scale)}, "sensor": sensor}


def sample_patient(population: PopulationConfig, base: PatientConfig, rng: np.random.Generator) -> PatientVariant:
    """A patient drawn uniformly from the population (subject, stage, then each parameter range; the sensor
    bias last, and only where the population has one)."""
    subject = population.subjects[int(rng.integers(len(population.subjects)))]
    stage = population.stages[int(rng.integers(len(population.stages)))]
    drawn = (rng.uniform(*population.reaction_delay), rng.uniform(*population.max_force_scale),
             rng.uniform(*population.noise_std_scale))
    bias = rng.uniform(-population.sensor_bias, population.sensor_bias, 3) if population.sensor_bias > 0 else None
    return PatientVariant(subject, int(stage), patient_overrides(base, *drawn, sensor_bias=bias))


def out_of_range_variants(population: PopulationConfig, subject: str, stage: int = 6,
                          base: PatientConfig | None = None) -> list[PatientVariant]:
    """Patients each with one parameter outside its training range (by half the range's width, at
    least 30 %), the others nominal (configs/patient.yaml); kept inside the patient config's bounds."""
    base = base or PatientConfig.load()
    nominal = {"reaction_delay": base.reaction_delay, "max_force_scale": 1.0, "noise_std_scale": 1.0}

    def beyond(pair: tuple[float, float], side: int) -> float:
        width = max(pair[1] - pair[0], 0.3 * abs(pair[1 if side > 0 else 0]))
        return pair[1] + 0.5 * width if side > 0 else pair[0] - 0.5 * width

    choices = {
        "slow_reaction": ("reaction_delay", min(beyond(population.reaction_delay, +1), 0.5)),
        "weak_effort": ("max_force_scale", max(beyond(population.max_force_scale, -1), 0.05)),
        "strong_effort": ("max_force_scale", beyond(population.max_force_scale, +1)),
        "noisy_sensor": ("noise_std_scale", beyond(population.noise_std_scale, +1)),
    }
    variants = []
    for name, (param, value) in choices.items():
        params = {**nominal, param: value}
        variants.append(PatientVariant(subject, stage, patient_overrides(base, **params), name))
    return variants


class PopulationEnv(gym.Wrapper):
    """Re-creates the inner env for a newly drawn patient at every reset.

    ``np_random`` is the wrapper's own generator (not the inner env's): it draws the env id, the
    patient and the inner env's reset seed. ``reset(seed=s)`` re-seeds it; a reset without a seed
    continues its stream, so a vectorised env's auto-resets stay deterministic. ``info["patient"]``
    of each reset names the patient drawn. ``env_kwargs`` go to every inner ``gym.make`` (e.g.
    ``{"observation": "v2"}``), the same for every patient.
    """

    def __init__(self, env_ids: Sequence[str], population: PopulationConfig,
                 base_patient: PatientConfig | None = None, env_kwargs: dict[str, Any] | None = None) -> None:
        if not env_ids:
            raise ValueError("PopulationEnv needs at least one env id")
        from bilateral_env.physics import default_configs  # heavy (MuJoCo) only once an env is built

        self.env_ids = tuple(env_ids)
        self.population = population
        self.base_patient = base_patient or PatientConfig.load()
        self._configs = default_configs()  # shared by every inner env: parsed once, not per episode
        self.env_kwargs = dict(env_kwargs or {})
        self._rng: np.random.Generator | None = None
        first = PatientVariant(population.subjects[0], population.stages[0])
        super().__init__(self._make(self.env_ids[0], first))
        self.current: tuple[str, PatientVariant] = (self.env_ids[0], first)

    def _make(self, env_id: str, variant: PatientVariant) -> gym.Env:
        return gym.make(env_id, configs=self._configs, **self.env_kwargs, **variant.env_kwargs())

    @property
    def np_random(self) -> np.random.Generator:
        if self._rng is None:
            self._rng, _ = seeding.np_random()
        return self._rng

    @np_random.setter
    def np_random(self, value: np.random.Generator) -> None:
        self._rng = value

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            self._rng, _ = seeding.np_random(seed)
        rng = self.np_random
        env_id = self.env_ids[int(rng.integers(len(self.env_ids)))]
        variant = sample_patient(self.population, self.base_patient, rng)
        inner_seed = int(rng.integers(SEED_BOUND))
        self.env.close()
        self.env = self._make(env_id, variant)
        self.current = (env_id, variant)
        obs, info = self.env.reset(seed=inner_seed, options=options)
        info["patient"] = {"env_id": env_id, "subject": variant.subject, "stage": variant.stage,
                           **variant.patient}
        return obs, info
