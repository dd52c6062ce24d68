"""The episode's patient, drawn at reset: the generator of its schedule, its intended hand paths, its
drive per neural tick (effort, fatigue, spasms) and the spastic physiology's records.

Free functions of the env's setting (env.EnvOptions, the protocol, the configs) and the physics'
constants; draw_patient calls them in the order of the draws: the schedule's generator from the env's,
the intention and the spasms from the schedule's, the patient model's tremor and noise from the env's.
"""

from __future__ import annotations

import hashlib
from typing import NamedTuple

import numpy as np

from .intention import fatigue_capacity, spasm_levels
from .patient import Behaviour, PatientConfig, PatientModel, spasm_dofs
from .protocols import Intention, Protocol
from .spasticity import empty_state, spastic_params
from .swivel import transmission_sign
from .trajectories import exercise_duration


def schedule_generator(entropy: int, subject: str, stage: int) -> np.random.Generator:
    """A generator keyed by the episode's draw and the patient (subject, stage): SeedSequence's spawn
    key, so that one seed gives different subjects and stages different schedules."""
    key = int.from_bytes(hashlib.sha256(f"{subject}/stage{stage}".encode()).digest()[:8], "little")
    return np.random.default_rng(np.random.SeedSequence(entropy, spawn_key=(key,)))


def schedule_rng(rng: np.random.Generator, options) -> np.random.Generator:
    """The generator of the patient's schedule (intention, spasms). The spastic patient's depends on
    the patient as well as the seed (issue 20: a schedule fixed by the seed alone lets the exercise's
    clock give the patient's state away across subjects); the others' is the env's own."""
    if options.behaviour != "spastic":
        return rng
    return schedule_generator(int(rng.integers(2**63)), options.subject, options.stage)


class Intended(NamedTuple):
    """The patient's intention in the training mode and its hand paths at the neural rate (ground truth)."""

    intention: Intention
    world: np.ndarray          # (n, 2, 3): both hands, world frame (the slave's through the mirror map)
    master_frame: np.ndarray   # (n, 2, 3): both hands in the master's frame, as the info gives them


def draw_intended(*, protocol: Protocol, options, exercises, patient_cfg: PatientConfig, training, neural_dt: float,
                  shoulder_master: np.ndarray, rest: np.ndarray, mirror, rng: np.random.Generator) -> Intended:
    """The protocol's intention over the exercise at the neural rate, in the training mode (``rest``:
    where the unilateral mode's unaffected hand rests, the reference's start)."""
    n = int(round(exercise_duration(exercises, options.exercise) / neural_dt)) + 2
    t = np.arange(n) * neural_dt
    reference = protocol.reference_at(t, exercises, options.exercise, shoulder_master)
    intention = protocol.intention(t, reference, exercises, options.exercise, patient_cfg, options.subject,
                                   options.behaviour, rng)
    intention = training.intention(intention, rest)
    master_frame = np.stack([intention.master, intention.slave], axis=1)
    return Intended(intention, np.stack([intention.master, mirror.to_slave(intention.slave)], axis=1), master_frame)


def draw_behaviour(*, effort: np.ndarray, options, exercises, patient_cfg: PatientConfig, arm_profiles,
                   neural_dt: float, sides: np.ndarray, rng: np.random.Generator) -> Behaviour:
    """The patient's drive per neural tick: the intention's ``effort``; for the adaptive and spastic
    patients also the arms' fatigue and spasms (configs/patient.yaml); drawn after the intention."""
    effort = np.concatenate([effort, effort[-1:]])   # (n_ticks, 2)
    n_ticks = len(effort)
    if options.behaviour == "paper":
        return Behaviour.none(n_ticks)._replace(effort=effort)
    t = np.arange(n_ticks) * neural_dt
    span = exercise_duration(exercises, options.exercise)
    capacity = np.stack([fatigue_capacity(t, p.fatigue, span) for p in arm_profiles], axis=1)
    spasm = np.stack([spasm_levels(t, p.spasm_rate, patient_cfg.spasm.duration, rng) for p in arm_profiles], 1)
    dofs = np.stack([spasm_dofs(patient_cfg.spasm.pattern, p.spasm_torque, side)
                     for p, side in zip(arm_profiles, sides)])
    return Behaviour(effort, capacity, spasm, dofs)


def spastic_records(*, options, protocol: Protocol, exercises, patient_cfg: PatientConfig, physics,
                    intended: np.ndarray):
    """The spastic physiology's records (spasticity.py: parameters, empty state) for the spastic
    patient, else None; ``intended`` the world-frame paths, ``physics`` read for its constants."""
    if options.behaviour != "spastic":
        return None
    cfg = patient_cfg
    plane = protocol.plane(exercises, options.exercise)
    params = spastic_params(cfg.spastic, cfg.spastic_stage(options.stage), options.subject,
                            physics.neural_dt, int(round(cfg.reflex_delay / physics.neural_dt)),
                            physics.shoulders, physics.q_arm0, intended, plane, physics.sides)
    return params, empty_state(len(intended) + 1)


def swivel_mirror(patient_cfg: PatientConfig, mirror_R: np.ndarray) -> float:
    """What carries the unaffected arm's swivel to the affected arm's tone target (patient.yaml
    swivel_target): 002 2.3's transmission where the exercise mirrors the arms, else 0 (its start)."""
    if patient_cfg.passive.swivel_target != "transmitted":
        return 0.0
    return transmission_sign(mirror_R) or 0.0


class EpisodePatient(NamedTuple):
    """The episode's patient: its intention, intended paths (world and master frame), drive, model."""

    intention: Intention
    intended: np.ndarray
    intended_master_frame: np.ndarray
    behaviour: Behaviour
    model: PatientModel


def draw_patient(*, protocol: Protocol, options, training, exercises, patient_cfg: PatientConfig, arm_profiles,
                 physics, mirror, rest: np.ndarray, rng: np.random.Generator) -> EpisodePatient:
    """The episode's patient from the env's generator ``rng`` (module docstring); ``physics`` read for
    its constants (neural period, shoulders, the arms' start posture, sides), ``rest`` the reference's start."""
    schedule = schedule_rng(rng, options)
    intention, intended, master_frame = draw_intended(
        protocol=protocol, options=options, exercises=exercises, patient_cfg=patient_cfg, training=training,
        neural_dt=physics.neural_dt, shoulder_master=physics.shoulders[0], rest=rest, mirror=mirror, rng=schedule)
    behaviour = draw_behaviour(effort=intention.effort, options=options, exercises=exercises,
                               patient_cfg=patient_cfg, arm_profiles=arm_profiles, neural_dt=physics.neural_dt,
                               sides=physics.sides, rng=schedule)
    spastic = spastic_records(options=options, protocol=protocol, exercises=exercises, patient_cfg=patient_cfg,
                              physics=physics, intended=intended)
    model = PatientModel(patient_cfg, arm_profiles, physics.neural_dt, physics.q_arm0,
                         protocol.voluntary_path(intended), rng, len(intended) + 1, options.subject, behaviour,
                         swivel_mirror=swivel_mirror(patient_cfg, mirror.R), spastic=spastic)
    return EpisodePatient(intention, intended, master_frame, behaviour, model)
