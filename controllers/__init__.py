"""Policies that choose admittance gains from observations, without simulator access.

- :mod:`controllers.fuzzy`: the vectorised Mamdani inference of paper 000 (Table 1, eq. (6)).
- :mod:`controllers.baselines`: the fuzzy gain scheduler, a fixed-gain admittance and a stiff
  position control, all with the Stable-Baselines3 ``predict`` protocol.
- :mod:`controllers.references`: the benchmark's searched references (best fixed gains, the oracle).
- :mod:`controllers.registry`: the one table of policy names (``make_policy(name, family, patient)``).
"""

from controllers.baselines import (
    FixedGainAdmittance,
    FuzzyGainScheduler,
    StiffPositionControl,
)
from controllers.fuzzy import RULE_TABLE, FuzzyConfig, FuzzyInference
from controllers.registry import make_policy

__all__ = [
    "RULE_TABLE",
    "FixedGainAdmittance",
    "FuzzyConfig",
    "FuzzyGainScheduler",
    "FuzzyInference",
    "StiffPositionControl",
    "make_policy",
]
