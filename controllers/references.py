"""The benchmark's reference policies (issue 11): the constant extremes, the best fixed gains, the oracle.

- ``limp`` (U = -1), ``nominal`` (U = 0), ``stiff`` (U = +1): constant actions over the whole gain
  range (configs/admittance.yaml);
- ``best_fixed``: the constant (U_B, U_K) that scored best per family on the training patients;
- ``oracle``: a privileged scheduler that reads the patient's ground truth from the env's info (the
  phase of each hand, resting, moving or holding, and the affected arm's spasms) and sets each arm's
  gains from a per-family table of phase -> (U_B, U_K), searched on the training patients.

Both searched references live in configs/references.yaml, written by ``bilateral-bench
search-references`` (benchmarks/search_references.py), which records the search that found them. The
oracle is the benchmark's upper reference: it knows what no observation tells (``privileged``), so a
learned scheduler that reaches it has learned to infer the patient's state.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bilateral_env import BRUNNSTROM_STAGES
from bilateral_env.config import ConfigError, bounds, config_path, from_mapping, load_yaml
from bilateral_env.intention import PHASES
from bilateral_env.layout import action_from_gains
from controllers.baselines import ConstantGains, LimpAdmittance, NominalAction, StiffPositionControl

SPASM = "spasm"                      # the oracle's extra state: the arm is in a spasm
ORACLE_STATES = (*PHASES, SPASM)
SPASM_LEVEL = 0.2                    # spasm level (info["spasm"]) above which an arm counts as in a spasm
_U = bounds(-1.0, 1.0)


@dataclass(frozen=True)
class Gains:
    """A normalised (U_B, U_K) pair, the same on every axis."""

    damping: float = field(metadata=_U)
    stiffness: float = field(metadata=_U)


@dataclass(frozen=True)
class FamilyReferences:
    best_fixed: Gains
    oracle: dict[str, Gains]         # ORACLE_STATES -> gains; states the family never sees may be absent

    def __post_init__(self) -> None:
        unknown = set(self.oracle) - set(ORACLE_STATES)
        if unknown:
            raise ConfigError(f"references.yaml: unknown oracle states {sorted(unknown)}; states are {ORACLE_STATES}")


@dataclass(frozen=True)
class ReferencesConfig:
    families: dict[str, FamilyReferences]

    @classmethod
    def load(cls, path: str | Path | None = None) -> ReferencesConfig:
        return load_searched(cls, path, SEARCHED_FILES["v1"], "bilateral-bench search-references")

    def family(self, family: str) -> FamilyReferences:
        return family_of(self.families, family, "references.yaml")


SEARCHED_FILES = {"v1": "references.yaml", "v2": "references_v2.yaml"}   # each patient's searched file


def load_searched(cls, path: str | Path | None, name: str, command: str):
    """A searched references file: its 'search' record (provenance) checked, the rest validated as cls."""
    data = load_yaml(path or config_path(name))
    if not isinstance(data, dict) or "search" not in data:
        raise ConfigError(f"{name}: expected the 'search' record and 'families' that {command} writes")
    return from_mapping(cls, {k: v for k, v in data.items() if k != "search"}, name)


def family_of(families: dict, family: str, name: str):
    if family not in families:
        raise ConfigError(f"{name}: no references for family {family!r}; families: {sorted(families)}")
    return families[family]


class PhaseOracle:
    """Each arm's gains from its hand's ground-truth state (info["phase"], info["spasm"]) by a table.

    ``privileged``: the rollout (engine.rollout) hands it every info before the next predict; its
    action applies to the coming period, so it acts on the state of the step just simulated.
    """

    privileged = True

    def __init__(self, table: dict[str, Gains]) -> None:
        self.table = table
        self.state = None

    def observe(self, info: dict[str, Any]) -> None:
        phase, spasm = np.asarray(info["phase"]), np.asarray(info["spasm"])
        self.state = [SPASM if spasm[r] > SPASM_LEVEL else PHASES[int(phase[r])] for r in range(2)]

    def _gains(self, state: str) -> Gains:
        if state not in self.table:
            raise KeyError(f"the oracle's table has no gains for the state {state!r} (configs/references.yaml)")
        return self.table[state]

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        if self.state is None:
            raise RuntimeError("the oracle is privileged: call observe(info) after reset and each step")
        gains = [self._gains(s) for s in self.state]
        u_b = np.repeat([[g.damping] for g in gains], 3, axis=1)
        u_k = np.repeat([[g.stiffness] for g in gains], 3, axis=1)
        return action_from_gains(u_b, u_k).astype(np.float32), state


CONSTANTS = {"limp": LimpAdmittance, "nominal": NominalAction, "stiff": StiffPositionControl}


def make_reference(name: str, family: str | None = None, config: ReferencesConfig | None = None):
    """A reference policy by name (module docstring); ``best_fixed`` and ``oracle`` need the family."""
    if name in CONSTANTS:
        return CONSTANTS[name]()
    if name not in ("best_fixed", "oracle"):
        raise ValueError(f"unknown reference policy {name!r}; valid: {[*CONSTANTS, 'best_fixed', 'oracle']}")
    if family is None:
        raise ValueError(f"reference policy {name!r} is per episode family: give the family")
    refs = (config or ReferencesConfig.load()).family(family)
    if name == "best_fixed":
        return ConstantGains(refs.best_fixed.damping, refs.best_fixed.stiffness)
    return PhaseOracle(refs.oracle)


# ----------------------------------------------------------------------------- the spastic patient (v2)
# References a reviewer can trust (issue 20): each arm and each axis group has its own gains, and the
# oracle reads the v2 patient's continuous state. Axis groups of the patient frame, fixed axes as the
# admittance's are, the same for every exercise of a family, in one of two groupings:
# - "plane": horizontal (x, y) and vertical (z), the one the arm's weight, its slacking and its
#   elevation's end range load;
# - "axis": x, y and z each alone, the 12-value action itself: what every family is searched with now
#   (benchmarks/spastic_search.py FAMILY_GROUPING), as the plane grouping's best constants lost to per-axis
#   ones (docs/results/search_v2/README.md, fifth session). "plane" stays for the files of those first
#   searches (active's installed references).
AXIS_GROUPINGS = {"plane": {"horizontal": (0, 1), "vertical": (2,)}, "axis": {"x": (0,), "y": (1,), "z": (2,)}}
GROUP_AXES = {name: axes for grouping in AXIS_GROUPINGS.values() for name, axes in grouping.items()}
# The spastic patient's continuous states (info, per arm), each mapped onto [0, 1]: the spasm's level,
# the stretch reflex's and the end range's torque over FEATURE_TORQUE_NM, the drive slacking has taken.
FEATURES = ("spasm", "reflex", "end_range", "slack")
FEATURE_TORQUE_NM = 5.0
FEATURE_STATE_LEVEL = 0.2            # a feature above this names the arm's state (PhaseStateOracle.state)
ORACLE_STAGES = tuple(map(str, BRUNNSTROM_STAGES))   # the stages an oracle's offsets name ("5", "6", "7")
_SLOPE = bounds(-2.0, 2.0)


def grouping_of(groups: Any, where: str) -> str:
    """The AXIS_GROUPINGS name whose groups are exactly ``groups``; ConfigError naming them otherwise."""
    for name, grouping in AXIS_GROUPINGS.items():
        if set(groups) == set(grouping):
            return name
    raise ConfigError(f"references_v2.yaml: {where} gives the axis groups {sorted(groups)}; one grouping's, "
                      f"all of it: {[list(g) for g in AXIS_GROUPINGS.values()]}")


@dataclass(frozen=True)
class Slope:
    """How much U_B and U_K move per unit of a state feature (every axis group)."""

    damping: float = field(metadata=_SLOPE)
    stiffness: float = field(metadata=_SLOPE)


@dataclass(frozen=True)
class _Grouped:
    """One value per axis group of one grouping (AXIS_GROUPINGS): the groups it sets are one grouping's."""

    def __post_init__(self) -> None:
        grouping_of(self.named(), type(self).__name__)

    def named(self) -> dict[str, Any]:
        """Group name -> value, in the grouping's order."""
        return {name: getattr(self, name) for name in GROUP_AXES if getattr(self, name) is not None}

    @property
    def grouping(self) -> str:
        return grouping_of(self.named(), type(self).__name__)


@dataclass(frozen=True)
class GroupGains(_Grouped):
    """(U_B, U_K) of each axis group of one arm."""

    horizontal: Gains | None = None
    vertical: Gains | None = None
    x: Gains | None = None
    y: Gains | None = None
    z: Gains | None = None


@dataclass(frozen=True)
class GroupSlopes(_Grouped):
    """How much each axis group's U_B and U_K move at one Brunnstrom stage (an oracle's stage offset)."""

    horizontal: Slope | None = None
    vertical: Slope | None = None
    x: Slope | None = None
    y: Slope | None = None
    z: Slope | None = None


@dataclass(frozen=True)
class ArmSchedule:
    """One arm's oracle: gains per phase (intention.PHASES), plus a slope per feature (FEATURES), plus an
    offset per Brunnstrom stage of the affected arm (info["stage"]; keys "5", "6", "7"): the patient's
    parameters, known to a privileged teacher as the terrain's are in Lee et al. 2020, and left for a
    student to infer from its history."""

    phases: dict[str, GroupGains]
    features: dict[str, Slope] = field(default_factory=dict)
    stages: dict[str, GroupSlopes] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name, known, where in ((set(self.phases), PHASES, "phases"), (set(self.features), FEATURES, "features"),
                                   (set(self.stages), ORACLE_STAGES, "stages")):
            if name - set(known):
                raise ConfigError(f"references_v2.yaml: unknown oracle {where} {sorted(name - set(known))}; "
                                  f"valid: {list(known)}")
        if self.stages and set(self.stages) != set(ORACLE_STAGES):   # else a missing one fails mid-episode
            raise ConfigError(f"references_v2.yaml: the oracle's stages give {sorted(self.stages)}; an offset "
                              f"for every stage {list(ORACLE_STAGES)}, or none")
        groupings = {g.grouping for g in [*self.phases.values(), *self.stages.values()]}
        if len(groupings) > 1:   # a stage offset moves the phase's groups: the same ones
            raise ConfigError(f"references_v2.yaml: an arm's phases and stage offsets mix the axis groupings "
                              f"{sorted(groupings)}; one of them throughout")


@dataclass(frozen=True)
class SpasticFamilyReferences:
    best_fixed: dict[str, GroupGains]        # ROLES -> gains
    oracle: dict[str, ArmSchedule]           # ROLES -> schedule


@dataclass(frozen=True)
class SpasticReferencesConfig:
    families: dict[str, SpasticFamilyReferences]

    @classmethod
    def load(cls, path: str | Path | None = None) -> SpasticReferencesConfig:
        return load_searched(cls, path, SEARCHED_FILES["v2"], "bilateral-bench search-references --patient v2")

    def family(self, family: str) -> SpasticFamilyReferences:
        return family_of(self.families, family, "references_v2.yaml")


def group_action(per_arm: list[dict[str, Gains]]) -> np.ndarray:
    """The 12-value action of each arm's per-group gains (master, slave; group name -> gains), whose groups
    cover the three axes (one grouping's, as GroupGains checks)."""
    u_b, u_k = np.full((2, 3), np.nan), np.full((2, 3), np.nan)
    for r, gains in enumerate(per_arm):
        for group, g in gains.items():
            axes = list(GROUP_AXES[group])
            u_b[r, axes], u_k[r, axes] = g.damping, g.stiffness
    if np.isnan(u_b).any() or np.isnan(u_k).any():
        raise ValueError(f"axis groups {[sorted(g) for g in per_arm]} leave an axis without gains")
    return action_from_gains(u_b, u_k).astype(np.float32)


class ArmGroupConstant:
    """A constant action with per-arm, per-axis-group gains: the v2 best_fixed."""

    def __init__(self, per_arm: dict[str, GroupGains]) -> None:
        self.action = group_action([per_arm["master"].named(), per_arm["slave"].named()])

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        obs = np.asarray(obs)
        return (np.broadcast_to(self.action, (*obs.shape[:-1], self.action.size)).copy(), state)


def state_features(info: dict[str, Any]) -> np.ndarray:
    """The spastic patient's FEATURES of each arm from an info, (2, 4) in [0, 1]."""
    torque = FEATURE_TORQUE_NM
    return np.clip(np.stack([np.asarray(info["spasm"], float), np.asarray(info["reflex"], float) / torque,
                             np.asarray(info["end_range"], float) / torque, 1.0 - np.asarray(info["drive"], float)],
                            axis=1), 0.0, 1.0)


def arm_states(phases: list[str], features: np.ndarray) -> list[str]:
    """Each arm's state name from its phase and its state_features (2, 4): the strongest feature above
    FEATURE_STATE_LEVEL, else the phase (the v2 oracle's ``state``; the learnability probe's labels)."""
    strongest = features.argmax(axis=1)
    return [FEATURES[strongest[r]] if features[r, strongest[r]] > FEATURE_STATE_LEVEL else phases[r]
            for r in range(len(phases))]


def spastic_state(info: dict[str, Any]) -> tuple[list[str], np.ndarray]:
    """The v2 patient's state per arm as the v2 oracle reads it from an info, whatever its table: the
    state names (arm_states) and the continuous features (state_features, (2, 4))."""
    features = state_features(info)
    return arm_states([PHASES[int(p)] for p in np.asarray(info["phase"])], features), features


class PhaseStateOracle:
    """The v2 oracle: each arm's gains from its phase (info["phase"]) by a table, moved by a slope per
    continuous state feature (state_features) and, where its table has them, by the offset of the
    affected arm's Brunnstrom stage (info["stage"]), per axis group, clipped to [-1, 1]. Privileged like
    PhaseOracle: ``observe(info)`` before each ``predict``. ``state`` names each arm's state: its
    strongest feature above FEATURE_STATE_LEVEL, else its phase."""

    privileged = True

    def __init__(self, schedule: dict[str, ArmSchedule]) -> None:
        self.schedule = [schedule["master"], schedule["slave"]]
        self.state: list[str] | None = None
        self._phase = self._features = self._stage = None

    def observe(self, info: dict[str, Any]) -> None:
        self._phase = [PHASES[int(p)] for p in np.asarray(info["phase"])]
        self._features = state_features(info)
        self._stage = str(info["stage"]) if "stage" in info else None
        self.state = arm_states(self._phase, self._features)

    def _stage_offset(self, arm: ArmSchedule) -> GroupSlopes | None:
        if not arm.stages:
            return None
        if self._stage not in arm.stages:
            raise KeyError(f"the oracle's table has no offset for the stage {self._stage!r} (references_v2.yaml; "
                           "info['stage'] comes from the v2 envs)")
        return arm.stages[self._stage]

    def _arm_gains(self, r: int) -> dict[str, Gains]:
        arm = self.schedule[r]
        if self._phase[r] not in arm.phases:
            raise KeyError(f"the oracle's table has no gains for the phase {self._phase[r]!r} (references_v2.yaml)")
        base, offset = arm.phases[self._phase[r]], self._stage_offset(arm)
        offsets = offset.named() if offset is not None else {}
        d_b = sum(arm.features[f].damping * self._features[r, i] for i, f in enumerate(FEATURES) if f in arm.features)
        d_k = sum(arm.features[f].stiffness * self._features[r, i] for i, f in enumerate(FEATURES) if f in arm.features)

        def moved(g: Gains, group: str) -> Gains:
            b, k = g.damping + d_b, g.stiffness + d_k
            if group in offsets:
                b, k = b + offsets[group].damping, k + offsets[group].stiffness
            return Gains(float(np.clip(b, -1, 1)), float(np.clip(k, -1, 1)))
        return {group: moved(g, group) for group, g in base.named().items()}

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        if self.state is None:
            raise RuntimeError("the oracle is privileged: call observe(info) after reset and each step")
        return group_action([self._arm_gains(0), self._arm_gains(1)]), state


def make_spastic_reference(name: str, family: str, config: SpasticReferencesConfig | None = None):
    """A v2 reference policy by name: the constants, or the family's searched best_fixed / oracle."""
    if name in CONSTANTS:
        return CONSTANTS[name]()
    if name not in ("best_fixed", "oracle"):
        raise ValueError(f"unknown reference policy {name!r}; valid: {[*CONSTANTS, 'best_fixed', 'oracle']}")
    refs = (config or SpasticReferencesConfig.load()).family(family)
    return ArmGroupConstant(refs.best_fixed) if name == "best_fixed" else PhaseStateOracle(refs.oracle)
