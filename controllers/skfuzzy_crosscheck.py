"""The same Mamdani system built in scikit-fuzzy: an independent implementation to check
:class:`controllers.fuzzy.FuzzyInference` against (tests) and to time it beside (benchmarks).

scikit-fuzzy is a test-only dependency (``pip install -e '.[test]'``); nothing at run time needs it.
It evaluates a crisp input's membership by linear interpolation of the membership function sampled on
the input universe, so the input universes here are sampled much more finely than the output one
(default 20,001 points: interpolation error ~ step^2 / (8 sigma^2), below 1e-7 for sigma >= 0.1).
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from controllers.fuzzy import LABELS, RULE_TABLE, UNIVERSE, FuzzyConfig, MembershipConfig

DEFAULT_INPUT_POINTS = 20_001


def _import_skfuzzy_control() -> Any:
    try:
        import skfuzzy.control as ctrl
    except ImportError as err:  # pragma: no cover - depends on the environment
        raise ImportError("scikit-fuzzy is needed for the reference implementation: "
                          "pip install -e '.[test]'  (or pip install scikit-fuzzy==0.5.0)") from err
    return ctrl


def _add_gaussian_terms(variable: Any, mf: MembershipConfig) -> None:
    import skfuzzy

    for label, centre, sigma in zip(LABELS, mf.centres, mf.sigmas, strict=True):
        variable[label] = skfuzzy.gaussmf(variable.universe, centre, sigma)


def build_skfuzzy_simulation(config: FuzzyConfig, input_points: int = DEFAULT_INPUT_POINTS) -> Any:
    """A ``ControlSystemSimulation`` of Table 1 with ``config``'s sets, min AND, max aggregation and
    the centroid on ``config.centroid_resolution`` output points; inputs 'E', 'EC', output 'U'.

    ``clip_to_bounds=True`` saturates inputs to [-1, 1], as FuzzyInference does; ``cache=False``
    makes every ``compute()`` a full evaluation (for timing).
    """
    ctrl = _import_skfuzzy_control()
    e = ctrl.Antecedent(np.linspace(*UNIVERSE, input_points), "E")
    ec = ctrl.Antecedent(np.linspace(*UNIVERSE, input_points), "EC")
    u = ctrl.Consequent(np.linspace(*UNIVERSE, config.centroid_resolution), "U", defuzzify_method="centroid")
    for variable, mf in ((e, config.e), (ec, config.ec), (u, config.u)):
        _add_gaussian_terms(variable, mf)
    u.accumulation_method = np.fmax
    rules = [ctrl.Rule(ec[ec_label] & e[e_label], u[RULE_TABLE[i][j]], and_func=np.fmin)
             for i, ec_label in enumerate(LABELS) for j, e_label in enumerate(LABELS)]
    system = ctrl.ControlSystem(rules)
    return ctrl.ControlSystemSimulation(system, clip_to_bounds=True, cache=False)


def skfuzzy_infer(simulation: Any, e: np.ndarray | float, ec: np.ndarray | float) -> np.ndarray:
    """U from a simulation of :func:`build_skfuzzy_simulation`, for scalar or 1-D inputs."""
    simulation.input["E"] = e
    simulation.input["EC"] = ec
    with warnings.catch_warnings():  # scikit-fuzzy 0.5 passes np.maximum its output positionally
        warnings.simplefilter("ignore", DeprecationWarning)
        simulation.compute()
    return np.asarray(simulation.output["U"], dtype=np.float64)
