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
        data = load_yaml(path or config_path("references.yaml"))
        if not isinstance(data, dict) or "search" not in data:
            raise ConfigError("references.yaml: expected the 'search' record and 'families' that "
                              "bilateral-bench search-references writes")
        # 'search' records how the references were found (provenance); the policies need the rest.
        return from_mapping(cls, {k: v for k, v in data.items() if k != "search"}, "references.yaml")

    def family(self, family: str) -> FamilyReferences:
        if family not in self.families:
            raise ConfigError(f"references.yaml: no references for family {family!r}; families: "
                              f"{sorted(self.families)}")
        return self.families[family]


class PhaseOracle:
    """Each arm's gains from its hand's ground-truth state (info["phase"], info["spasm"]) by a table.

    ``privileged``: the rollout (benchmarks.rollout) hands it every info before the next predict; its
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
