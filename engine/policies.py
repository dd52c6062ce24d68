"""Policies by spec, for every command: a name of controllers.registry or the path of an agent's ``.zip``.

Importing this module registers the agents' ``.zip`` loader (engine.agent_file), so that a spec is
resolved the same way wherever it is given. The name lists below derive from the registry's entries.
"""

from __future__ import annotations

import os

from controllers import registry
from engine import agent_file  # noqa: F401  (registers the .zip loader)
from engine.rollout import Policy

BASELINE_NAMES = registry.names(baseline=True)          # compare's baselines: fuzzy, fixed and the constants
REFERENCE_NAMES = registry.names(reference=True)        # the benchmark's references
FAMILY_REFERENCES = registry.names(per_family=True)     # the references searched per episode family
BENCHMARK_POLICIES = registry.benchmark_defaults()      # the benchmark's default policies, in its order


def load_policy(spec: str | os.PathLike, family: str | None = None, patient: str = "v1") -> Policy:
    """A policy from a spec: a registered name (``controllers.registry.names()``) or the path of an
    agent's ``.zip``.

    The per-family references ("best_fixed", "oracle") need ``family`` (``bilateral_env.FAMILIES``) and
    take the ``patient``'s searched tables ("v1" references.yaml, "v2" references_v2.yaml); the other
    names ignore both. Raises ValueError for any other spec, a per-family reference without a family or
    a patient other than v1/v2, FileNotFoundError for a missing model file; a model file is read by
    :func:`engine.agent_file.load_agent`, which names what is wrong with it (not an SB3 model, an
    observation layout that does not match) and needs the 'rl' extra (ImportError with the hint).
    """
    return registry.make_policy(spec, family, patient)
