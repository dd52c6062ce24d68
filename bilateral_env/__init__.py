"""bilateral-rehab: Gymnasium envs of paper 000's bilateral rehabilitation system.

Importing the package registers the env ids; entry points are strings, so nothing heavy (MuJoCo,
pinocchio) is imported until an env is made. Where there is no display and ``MUJOCO_GL`` is unset, the
first rgb_array frame switches MuJoCo to OSMesa (rendering.ensure_offscreen_gl): rendering works headless,
and a process that does not render does not load the OSMesa stack.
"""

from __future__ import annotations

import warnings

from gymnasium.envs.registration import register, registry

from . import trajectories
from .anthropometry import SubjectsConfig
from .kernel_cache import clear_stale_kernels
from .protocols import PROTOCOLS
from .trajectories import ExercisesConfig

# Before any kernel is called (numba loads a cached kernel at its first call): numba's cache does not see
# edits of a kernel's callees in other modules.
clear_stale_kernels()

# v0 (the paper's patient), v1 (the adaptive patient) and v2 (the spastic patient) are three patients, not
# old and new versions: Gymnasium's "is out of date, consider upgrading" warning on every v0 or v1 make
# would mislead.
warnings.filterwarnings("ignore", message=r".*The environment Bilateral\S*-v[01] is out of date",
                        category=DeprecationWarning)

ENTRY_POINT = "bilateral_env.env:BilateralRehabEnv"
CONTROL_RATE = 10.0  # Hz, paper 000's high-level loop

# id -> (protocol, exercise). The paper's first exercise is the default of each protocol; the other
# exercise is a registered variant. No id registers max_episode_steps: the env truncates itself at its
# exercise's end, so that ``exercise=`` and ``control_rate=`` given to gym.make set the episode's length.
ENV_IDS = {
    "BilateralPassive-v0": ("passive", "flexion"),
    "BilateralPassiveAbduction-v0": ("passive", "abduction"),
    "BilateralActive-v0": ("active", "flexion"),
    "BilateralActiveAbduction-v0": ("active", "abduction"),
    "BilateralSelfMimic-v0": ("self_mimic", "square"),
    "BilateralSelfCooperative-v0": ("self_cooperative", "square"),
}

# v1: the same protocols with the adaptive patient (issue 11; configs/patient.yaml): it rests and moves,
# holds, changes its target, has spasms and tires, so that no fixed gain suits it. The benchmark's ids.
ADAPTIVE_IDS = {env_id.replace("-v0", "-v1"): combo for env_id, combo in ENV_IDS.items()}

# v2: the spastic patient (issue 20; bilateral_env/spasticity.py): the adaptive patient's schedule, keyed
# by the patient as well as the seed, with a stretch reflex that catches, releases and beats in clonus,
# spasms that are muscles, end-range resistance, tone that declines, and an affected arm that slacks.
SPASTIC_IDS = {env_id.replace("-v0", "-v2"): combo for env_id, combo in ENV_IDS.items()}
BEHAVIOUR_OF_VERSION = {"v0": "paper", "v1": "adaptive", "v2": "spastic"}
PATIENT_IDS = {"v0": ENV_IDS, "v1": ADAPTIVE_IDS, "v2": SPASTIC_IDS}   # each patient's ids -> (protocol, exercise)



def families_of(env_ids: dict[str, tuple[str, str]]) -> dict[str, tuple[str, ...]]:
    """The episode families of a patient's ids: each id under its protocol's family (Protocol.family, one
    per protocol family of 000 II.C), in the ids' order."""
    families: dict[str, list[str]] = {}
    for env_id, (protocol, _) in env_ids.items():
        families.setdefault(PROTOCOLS[protocol].family, []).append(env_id)
    return {family: tuple(ids) for family, ids in families.items()}


# The benchmark's episode families, derived from the protocols: on the adaptive patient (FAMILIES, the
# benchmark's), the spastic patient (issue 20) and the paper's patient (what agents are trained on).
FAMILIES = families_of(ADAPTIVE_IDS)
SPASTIC_FAMILIES = families_of(SPASTIC_IDS)
PAPER_FAMILIES = families_of(ENV_IDS)
PATIENT_FAMILIES = {"v1": FAMILIES, "v2": SPASTIC_FAMILIES}   # the benchmark's families per patient
FAMILY_OF_PROTOCOL = {name: protocol.family for name, protocol in PROTOCOLS.items()}
# A family's admittance has a spring only where its protocols have a reference (the self protocols do not).
FAMILY_HAS_STIFFNESS = {family: all(p.has_reference for p in PROTOCOLS.values() if p.family == family)
                        for family in FAMILIES}

# The subjects' split and the Brunnstrom stages (000 Table 2) have one home, configs/subjects.yaml.
_SUBJECTS = SubjectsConfig.load()
TRAINING_SUBJECTS = _SUBJECTS.split.training
HELD_OUT_SUBJECTS = _SUBJECTS.split.held_out
BRUNNSTROM_STAGES = _SUBJECTS.stages


def references_of(env_id: str) -> str:
    """Which references (controllers.references) an env id's episodes use: "v2" for the spastic patient,
    "v1" for the others (the paper's patient has none of its own)."""
    return "v2" if patient_of(env_id) == "v2" else "v1"


def patient_of(env_id: str) -> str:
    """The patient version of a bilateral env id ("v0", "v1" or "v2", its suffix)."""
    version = env_id.rsplit("-", 1)[-1]
    if version not in BEHAVIOUR_OF_VERSION:
        raise ValueError(f"{env_id!r} is not a bilateral env id of a patient version {sorted(BEHAVIOUR_OF_VERSION)}")
    return version


# The config files every bilateral env reads (the world: robots, physics, safety, admittance, exercises,
# patient, subjects); its patient's score file joins them (config_files_of). A cached episode's key
# covers exactly these and its policy's (engine/keys.py); tests/test_experiment.py traces the reads.
WORLD_CONFIG_FILES = ("admittance.yaml", "exercises.yaml", "patient.yaml", "physics.yaml", "robots.yaml",
                      "safety.yaml", "subjects.yaml")


def config_files_of(env_id: str) -> tuple[str, ...]:
    """The config files (names in the package's configs/) an episode of a bilateral env id reads."""
    from .score import SCORE_FILES

    return (*WORLD_CONFIG_FILES, SCORE_FILES[BEHAVIOUR_OF_VERSION[patient_of(env_id)]])


def _stage_variant(env_id: str, stage: int) -> str:
    name, version = env_id.rsplit("-", 1)
    return f"{name}-Stage{stage}-{version}"


# Patient variants are registered ids (as MyoSuite registers its impairments): every protocol and
# exercise with the affected arm at each Brunnstrom stage, e.g. "BilateralActive-Stage5-v0".
STAGE_VARIANT_IDS = {_stage_variant(env_id, stage): (protocol, exercise, stage)
                     for env_id, (protocol, exercise) in (ENV_IDS | ADAPTIVE_IDS | SPASTIC_IDS).items()
                     for stage in BRUNNSTROM_STAGES}


def episode_steps(exercise: str, control_rate: float = CONTROL_RATE, exercises: ExercisesConfig | None = None) -> int:
    """Number of control steps of an exercise: where the env truncates its episodes (``n_nominal``)."""
    return trajectories.episode_steps(exercises or ExercisesConfig.load(), exercise, control_rate)


def _register_all() -> None:
    variants = {env_id: {"protocol": p, "exercise": e} for env_id, (p, e) in ENV_IDS.items()}
    variants |= {env_id: {"protocol": p, "exercise": e} for env_id, (p, e) in (ADAPTIVE_IDS | SPASTIC_IDS).items()}
    variants |= {env_id: {"protocol": p, "exercise": e, "stage": s} for env_id, (p, e, s) in STAGE_VARIANT_IDS.items()}
    for env_id in variants:
        behaviour = BEHAVIOUR_OF_VERSION[env_id.rsplit("-", 1)[1]]
        if behaviour != "paper":
            variants[env_id]["behaviour"] = behaviour
    for env_id, kwargs in variants.items():
        if kwargs["protocol"] not in PROTOCOLS:
            raise KeyError(f"{env_id}: unknown protocol {kwargs['protocol']!r}")
        if env_id not in registry:
            register(id=env_id, entry_point=ENTRY_POINT, kwargs=kwargs)


_register_all()

# Paper 004's system (bilateral_env/ipam): one arm held by two robots. Like the bilateral ids, no
# max_episode_steps: the env truncates at its movement's end (the committed hand-to-mouth recording:
# 8 s, IPAM_STEPS at the 10 Hz scheduler; a test holds the env to it).
IPAM_ENTRY_POINT = "bilateral_env.ipam.env:IpamEnv"
IPAM_IDS = {"IpamHandToMouth-v1": "P50M", "IpamHandToMouth-P05F-v1": "P05F", "IpamHandToMouth-P95M-v1": "P95M"}
IPAM_STEPS = 80
for _id, _subject in IPAM_IDS.items():
    if _id not in registry:
        register(id=_id, entry_point=IPAM_ENTRY_POINT, kwargs={"subject": _subject})
