"""Vectorised Mamdani inference of paper 000's fuzzy adaptation scheme (section II.B, Fig. 4).

Two inputs, E (normalised interaction force) and EC (normalised force derivative), and one output U,
each with seven Gaussian membership functions NL..PL on the normalised universe [-1, 1] (Fig. 4(b)).
The 49 rules of Table 1 are combined with min for AND. Two defuzzification modes:

``weighted_average``
    Paper eq. (6): U = sum W_i B_i / sum W_i, with W_i = min(mu_E, mu_EC) of rule i and B_i the centre
    of its output set.
``centroid``
    The standard Mamdani centroid: each rule's output Gaussian is clipped at W_i, the clipped sets are
    aggregated with max, and U is the centroid of the piecewise-linear interpolant of the aggregate on
    ``centroid_resolution`` equally spaced points of [-1, 1] (the same centroid scikit-fuzzy computes).

Inputs outside [-1, 1] are saturated to the universe edge before fuzzification: a force beyond the
normalisation range counts as the largest force, not as no force (a Gaussian far from every centre
would otherwise fire nothing).

The paper gives no membership centres or widths: they are stated assumptions in ``configs/fuzzy.yaml``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from bilateral_env.config import ConfigError, bounds, config_path, from_mapping, load_yaml

LABELS = ("NL", "NM", "NS", "O", "PS", "PM", "PL")
N_LABELS = len(LABELS)

# Paper 000, Table 1 ("Fuzzy rules"), transcribed cell by cell: RULE_TABLE[ec][e] is the output label
# for EC = LABELS[ec] (rows) and E = LABELS[e] (columns).
RULE_TABLE: tuple[tuple[str, ...], ...] = (
    # E:  NL    NM    NS    O     PS    PM    PL
    ("PL", "PL", "PL", "PL", "PM", "O", "O"),  # EC = NL
    ("PL", "PL", "PL", "PL", "PM", "O", "O"),  # EC = NM
    ("PM", "PM", "PM", "PM", "O", "NS", "NS"),  # EC = NS
    ("PM", "PM", "PS", "O", "NS", "NM", "NM"),  # EC = O
    ("PS", "PS", "O", "NM", "NM", "NM", "NM"),  # EC = PS
    ("O", "O", "NM", "NL", "NL", "NL", "NL"),  # EC = PM
    ("O", "O", "NM", "NL", "NL", "NL", "NL"),  # EC = PL
)

# Output label index of each rule, shape (EC, E).
RULE_OUTPUT_INDEX = np.array([[LABELS.index(label) for label in row] for row in RULE_TABLE])
RULE_OUTPUT_INDEX.flags.writeable = False
# The 49 rules (row-major over Table 1) grouped by output label, for a max per label with
# np.maximum.reduceat; Table 1 uses all seven labels, so no group is empty.
_RULES_BY_LABEL = np.argsort(RULE_OUTPUT_INDEX.ravel(), kind="stable")
_LABEL_STARTS = np.searchsorted(RULE_OUTPUT_INDEX.ravel()[_RULES_BY_LABEL], np.arange(N_LABELS))

DEFUZZIFICATIONS = ("weighted_average", "centroid")
Defuzzification = Literal["weighted_average", "centroid"]

UNIVERSE = (-1.0, 1.0)
# Elements per intermediate array when a batch is evaluated in chunks: 512 KiB of float64 stays in
# cache, which measured fastest for centroid (1.1 s for 120,000 outputs, against 1.8 s at 16 MiB).
_CHUNK_ELEMENTS = 1 << 16
# Smallest total firing tolerated anywhere in the universe (far above float64 underflow).
_MIN_FIRING = 1e-200


@dataclass(frozen=True)
class MembershipConfig:
    """Seven Gaussian membership functions NL..PL on [-1, 1] (000 Fig. 4(b))."""

    centres: tuple[float, ...] = field(metadata=bounds(*UNIVERSE))
    """Centre of each set, NL first; strictly increasing."""
    sigmas: tuple[float, ...] = field(metadata=bounds(0.0, open_lo=True))
    """Standard deviation of each set."""

    def __post_init__(self) -> None:
        for name in ("centres", "sigmas"):
            if len(getattr(self, name)) != N_LABELS:
                raise ConfigError(f"{name}: expected {N_LABELS} values ({', '.join(LABELS)}), "
                                  f"got {len(getattr(self, name))}")
        if any(b <= a for a, b in zip(self.centres, self.centres[1:], strict=False)):
            raise ConfigError(f"centres must be strictly increasing, got {list(self.centres)}")


@dataclass(frozen=True)
class ArmInputRanges:
    """Normalisation of one handle's force for the scheduler: E = |f| / force_n, EC from df / dforce."""

    force_n: float = field(metadata=bounds(0.0, open_lo=True))
    """Force magnitude mapped to E = 1 (PL), N."""
    dforce_n_per_s: float = field(metadata=bounds(0.0, open_lo=True))
    """Force rate mapped to EC = +-1, N/s."""


@dataclass(frozen=True)
class InputRanges:
    master: ArmInputRanges
    slave: ArmInputRanges


@dataclass(frozen=True)
class OutputScales:
    """delta B (N s/m) and delta K (N/m) at U = +-1 (000 Fig. 3), about the nominal B0, K0."""

    damping: float = field(metadata=bounds(0.0, 1e5))
    stiffness: float = field(metadata=bounds(0.0, 1e6))


@dataclass(frozen=True)
class FuzzyConfig:
    """The fuzzy scheduler's assumptions, loaded from ``configs/fuzzy.yaml`` (the paper gives none)."""

    e: MembershipConfig
    ec: MembershipConfig
    u: MembershipConfig
    defuzzification: Defuzzification
    centroid_resolution: int = field(metadata=bounds(3, 1_000_001))
    """Number of equally spaced points of the output universe used by ``centroid``."""
    input_ranges: InputRanges
    output_scales: OutputScales

    def __post_init__(self) -> None:
        if self.defuzzification not in DEFUZZIFICATIONS:
            raise ConfigError(f"defuzzification: unknown mode {self.defuzzification!r}; "
                              f"valid modes are {list(DEFUZZIFICATIONS)}")
        step = (UNIVERSE[1] - UNIVERSE[0]) / (self.centroid_resolution - 1)
        if step > min(self.u.sigmas):
            raise ConfigError(f"centroid_resolution: {self.centroid_resolution} points leave a step of "
                              f"{step:.3g}, coarser than the narrowest output set (sigma "
                              f"{min(self.u.sigmas):.3g})")

    @classmethod
    def load(cls, path: str | Path | None = None) -> FuzzyConfig:
        path = config_path("fuzzy.yaml") if path is None else Path(path)
        return from_mapping(cls, load_yaml(path), where=path.name)


def push_inputs(force: np.ndarray, rate: np.ndarray, force_range: np.ndarray,
                rate_range: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """E and EC of Table 1 from a force (or joint force) and its rate, per channel (stated assumption,
    configs/fuzzy.yaml): E = |f| / force_range and EC = sign(f) df/dt / rate_range, so that the rules act
    on the magnitude of the push and on whether it grows (EC > 0) or is released (EC < 0), alike in
    either direction."""
    force = np.asarray(force, float)
    return np.abs(force) / force_range, np.sign(force) * np.asarray(rate, float) / rate_range


def gaussian_membership(x: np.ndarray, centres: np.ndarray, sigmas: np.ndarray) -> np.ndarray:
    """mu[..., k] = exp(-(x - c_k)^2 / (2 sigma_k^2)), the Gaussian curve of 000 Fig. 4(b)."""
    return np.exp(-0.5 * np.square((np.asarray(x)[..., None] - centres) / sigmas))


def weakest_membership(mf: MembershipConfig) -> float:
    """min over x in [-1, 1] of max_k mu_k(x): the least any input fires its strongest set.

    The max of unimodal curves has its minima at the universe edges or where two curves cross, and
    two Gaussians cross where (x - c1) / s1 = +-(x - c2) / s2, so checking those points is exact.
    """
    c, s = np.asarray(mf.centres), np.asarray(mf.sigmas)
    candidates = list(UNIVERSE)
    for i in range(N_LABELS):
        for j in range(i + 1, N_LABELS):
            candidates.append((c[i] * s[j] + c[j] * s[i]) / (s[i] + s[j]))
            if s[i] != s[j]:
                candidates.append((c[i] * s[j] - c[j] * s[i]) / (s[j] - s[i]))
    x = np.clip(candidates, *UNIVERSE)
    return float(gaussian_membership(x, c, s).max(axis=-1).min())


def symmetric_grid(points: int) -> np.ndarray:
    """``points`` equally spaced values on [-1, 1], exactly symmetric about 0 (np.linspace is not,
    by an ulp here and there)."""
    grid = np.linspace(*UNIVERSE, points)
    return 0.5 * (grid - grid[::-1])


def piecewise_linear_centroid_weights(grid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weights (moment, area) with y @ moment, y @ area the integrals of the piecewise-linear curve
    through y on ``grid``, whose ratio is its centroid (the centroid scikit-fuzzy computes).

    On a segment [x1, x2] of width h the exact integrals are area h (y1 + y2) / 2 and moment
    h (x1 (2 y1 + y2) + x2 (y1 + 2 y2)) / 6; summing segments gives one weight per grid point.
    """
    x1, x2 = grid[:-1], grid[1:]
    h = x2 - x1
    moment, area = np.zeros(grid.size), np.zeros(grid.size)
    moment[:-1] += h * (2 * x1 + x2) / 6
    moment[1:] += h * (x1 + 2 * x2) / 6
    area[:-1] += h / 2
    area[1:] += h / 2
    return moment, area


class MirrorFoldedRatio:
    """r = sum_j v_j a_j / sum_j v_j b_j along the last axis of v (n, L), summed in mirror pairs.

    Table 1 is antisymmetric under (EC, E) -> (-EC, -E), which reverses the row-major order of the
    rules, and the centroid grid is symmetric, which reverses the grid. Adding each term to its
    mirror image before summing makes U(-E, -EC) = -U(E, EC) and U(0, 0) = 0 exact, not to rounding,
    whenever the sets are symmetric; the formula is the plain ratio for any sets. It also avoids
    BLAS, whose rounding of a row depends on its position in the batch.
    """

    def __init__(self, a: np.ndarray, b: np.ndarray) -> None:
        weights = np.stack([a, b]).astype(np.float64)  # (2, L)
        length = weights.shape[1]
        half = (length + 1) // 2
        if length % 2:  # the self-mirrored middle term is counted once from each side
            weights[:, length // 2] /= 2
        self._weights = weights
        self._front = slice(0, half)
        self._back = slice(length - 1, length - half - 1 if length > half else None, -1)  # mirrors

    def __call__(self, values: np.ndarray) -> np.ndarray:
        terms = np.multiply(values[:, None, :], self._weights)  # (n, 2, L)
        sums = np.add.reduce(terms[:, :, self._front] + terms[:, :, self._back], axis=2)
        return sums[:, 0] / sums[:, 1]


class FuzzyInference:
    """Mamdani inference with Table 1 of paper 000; see the module docstring.

    ``infer(e, ec)`` takes arrays of any broadcastable shapes (one call evaluates every arm and axis of
    a step, or a batch of steps) and returns U of the broadcast shape, within [-1, 1].
    """

    def __init__(self, config: FuzzyConfig | None = None) -> None:
        config = FuzzyConfig.load() if config is None else config
        for name in ("e", "ec"):
            weakest = weakest_membership(getattr(config, name))
            if weakest < _MIN_FIRING:
                raise ConfigError(f"{name}: some inputs in [-1, 1] fire no set (max membership "
                                  f"{weakest:.3g}); widen the sigmas or spread the centres")
        self._config = config
        inputs = (config.e, config.ec)
        # Memberships of the stacked inputs (E, EC) are exp(gain * (x - centre)^2), shape (2, 1, 7).
        self._input_centres = np.array([mf.centres for mf in inputs])[:, None, :]
        self._input_gains = np.array([-0.5 / np.square(mf.sigmas) for mf in inputs])[:, None, :]
        # Eq. (6): U = sum W_i B_i / sum W_i over the 49 rules, B_i the centre of rule i's output set.
        rule_centres = np.asarray(config.u.centres)[RULE_OUTPUT_INDEX].ravel()
        self._eq6_ratio = MirrorFoldedRatio(rule_centres, np.ones_like(rule_centres))
        self._init_centroid(config)
        self._infer_chunk = (self._infer_weighted_average if config.defuzzification == "weighted_average"
                             else self._infer_centroid)
        per_output = RULE_OUTPUT_INDEX.size if config.defuzzification == "weighted_average" else (
            config.centroid_resolution)
        self._chunk_size = max(1, _CHUNK_ELEMENTS // per_output)

    def _init_centroid(self, config: FuzzyConfig) -> None:
        grid = symmetric_grid(config.centroid_resolution)
        self._output_mf = gaussian_membership(grid, np.asarray(config.u.centres),
                                              np.asarray(config.u.sigmas)).T  # (7, points)
        self._centroid_ratio = MirrorFoldedRatio(*piecewise_linear_centroid_weights(grid))

    @property
    def config(self) -> FuzzyConfig:
        return self._config

    @property
    def defuzzification(self) -> str:
        return self._config.defuzzification

    def infer(self, e: np.ndarray | float, ec: np.ndarray | float) -> np.ndarray:
        """U for inputs E and EC (normalised, saturated to [-1, 1]); float64 of the broadcast shape."""
        x, shape = _stacked_inputs(e, ec)
        n = x.shape[1]
        if n <= self._chunk_size:
            return self._infer_chunk(x).reshape(shape)
        u = np.empty(n)
        for start in range(0, n, self._chunk_size):
            stop = start + self._chunk_size
            u[start:stop] = self._infer_chunk(x[:, start:stop])
        return u.reshape(shape)

    def _rule_firing(self, x: np.ndarray) -> np.ndarray:
        """W (n, 49) = min(mu_EC, mu_E) of every rule, row-major over Table 1, for stacked x (2, n).

        Saturates ``x`` in place (it is the private copy made by :func:`_stacked_inputs`).
        """
        np.maximum(x, UNIVERSE[0], out=x)
        np.minimum(x, UNIVERSE[1], out=x)
        mu = x[:, :, None] - self._input_centres
        np.square(mu, out=mu)
        np.multiply(mu, self._input_gains, out=mu)
        np.exp(mu, out=mu)
        return np.minimum(mu[1, :, :, None], mu[0, :, None, :]).reshape(x.shape[1], RULE_OUTPUT_INDEX.size)

    def _infer_weighted_average(self, x: np.ndarray) -> np.ndarray:
        return self._eq6_ratio(self._rule_firing(x))

    def _infer_centroid(self, x: np.ndarray) -> np.ndarray:
        firing = self._rule_firing(x)[:, _RULES_BY_LABEL]
        label_strength = np.maximum.reduceat(firing, _LABEL_STARTS, axis=1)  # (n, 7)
        return self._centroid_ratio(self._aggregate(label_strength))

    def _aggregate(self, label_strength: np.ndarray) -> np.ndarray:
        """max over the 7 output sets of min(strength, mu(grid)), shape (n, points).

        A loop over the seven sets (not the rules) with in-place ufuncs: numpy's max reduction over
        the set axis of an (n, 7, points) temporary measured six times slower, with seven times the memory.
        """
        aggregate = np.minimum(label_strength[:, :1], self._output_mf[0])
        clipped = np.empty_like(aggregate)
        for k in range(1, N_LABELS):
            np.minimum(label_strength[:, k:k + 1], self._output_mf[k], out=clipped)
            np.maximum(aggregate, clipped, out=aggregate)
        return aggregate


def _stacked_inputs(e: np.ndarray | float, ec: np.ndarray | float) -> tuple[np.ndarray, tuple[int, ...]]:
    """(E, EC) as a fresh (2, n) float64 array and their broadcast shape; refuses bad input."""
    e = np.asarray(e, dtype=np.float64)
    ec = np.asarray(ec, dtype=np.float64)
    if e.shape != ec.shape:
        try:
            shape = np.broadcast_shapes(e.shape, ec.shape)
        except ValueError:
            raise ValueError(f"e and ec must have matching shapes, got {e.shape} and {ec.shape}") from None
        e, ec = np.broadcast_to(e, shape), np.broadcast_to(ec, shape)
    x = np.array((e, ec)).reshape(2, -1)
    # One dot product detects NaN and inf (the cheapest reduction); huge finite values that overflow
    # it are checked in full.
    flat = x.reshape(-1)
    if not math.isfinite(flat.dot(flat)) and not np.isfinite(x).all():
        bad = "e" if not np.isfinite(x[0]).all() else "ec"
        raise ValueError(f"{bad} contains NaN or inf")
    return x, e.shape

