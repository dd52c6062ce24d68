"""The admittance M dp'' + B dp' + K dp = f (000 eq. 2, sign as docs/design.md) integrated exactly."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from bilateral_env import admittance
from bilateral_env.admittance import AdmittanceConfig
from bilateral_env.config import ConfigError

M = np.array([[12.0, 1.5, -0.8], [1.5, 9.0, 0.4], [-0.8, 0.4, 15.0]])
B = np.array([120.0, 90.0, 150.0])
K = np.array([400.0, 250.0, 0.0])


def zoh_step(dp, dv, f, M, B, K, h):
    """admittance.zoh_step for one arm with the mass matrix M (the env passes M^-1 for both arms)."""
    p, v = admittance.zoh_step(np.atleast_2d(dp).astype(float), np.atleast_2d(dv).astype(float),
                            np.atleast_2d(f).astype(float), np.linalg.inv(M)[None], np.atleast_2d(B).astype(float),
                            np.atleast_2d(K).astype(float), h, 12)
    return p[0], v[0]


def test_zoh_step_matches_an_ode_solver():
    f = np.array([10.0, -5.0, 3.0])
    dp, dv = np.array([0.01, 0.0, -0.02]), np.array([0.0, 0.05, 0.0])

    def rhs(_, x):
        return np.concatenate([x[3:], np.linalg.solve(M, f - B * x[3:] - K * x[:3])])

    sol = solve_ivp(rhs, (0, 0.1), np.concatenate([dp, dv]), rtol=1e-12, atol=1e-14)
    p1, v1 = zoh_step(dp, dv, f, M, B, K, 0.1)
    np.testing.assert_allclose(p1, sol.y[:3, -1], atol=1e-10)
    np.testing.assert_allclose(v1, sol.y[3:, -1], atol=1e-9)


def test_steady_state_is_f_over_k_and_robot_yields_along_the_force():
    """000 Fig. 8(c): the robot yields in the direction of the patient's force; dp -> f/K."""
    f = np.array([8.0, 0.0, 20.0])
    K_full = np.array([400.0, 250.0, 500.0])
    dp, dv = np.zeros(3), np.zeros(3)
    for _ in range(400):
        dp, dv = zoh_step(dp, dv, f, M, B, K_full, 0.1)
    np.testing.assert_allclose(dp, f / K_full, rtol=1e-9, atol=1e-15)
    assert dp[2] > 0


def test_zero_force_from_rest_stays_at_rest():
    dp, dv = zoh_step(np.zeros(3), np.zeros(3), np.zeros(3), M, B, K, 0.1)
    assert np.all(dp == 0) and np.all(dv == 0)


def test_extreme_gains_stay_bounded():
    """Exact discretisation: no numerical blow-up for any admissible gains, even stiff ones."""
    dp, dv = np.array([0.05, 0, 0]), np.zeros(3)
    for _ in range(100):
        dp, dv = zoh_step(dp, dv, np.zeros(3), M, np.full(3, 1.0), np.full(3, 1e5), 0.1)
        assert np.all(np.abs(dp) <= 0.05 + 1e-12)


def test_config_refuses_ranges_that_are_empty_or_miss_the_nominal_gains(tmp_path):
    path = tmp_path / "adm.yaml"
    path.write_text("damping_range: [100, 50]\nstiffness_range: [10, 5000]\ndamping_nominal: 80\n"
                    "stiffness_nominal: 100\nmass_scale: 1\n")
    with pytest.raises(ConfigError, match="damping_range must be increasing"):
        AdmittanceConfig.load(path)
    path.write_text("damping_range: [40, 3000]\nstiffness_range: [10, 5000]\ndamping_nominal: 800\n"
                    "stiffness_nominal: 6000\nmass_scale: 1\n")
    with pytest.raises(ConfigError, match="stiffness_nominal 6000.0 is outside"):
        AdmittanceConfig.load(path)


def test_action_maps_geometrically_onto_the_gain_ranges():
    """U = -1, 0, +1 give the range's lower end, its geometric mean and its upper end; actions() inverts."""
    cfg = AdmittanceConfig.load()
    (b_lo, b_hi), (k_lo, k_hi) = cfg.damping_range, cfg.stiffness_range
    b, k = cfg.gains(np.array([-1.0, 0.0, 1.0]), np.array([-1.0, 0.0, 1.0]))
    np.testing.assert_allclose(b, [b_lo, np.sqrt(b_lo * b_hi), b_hi], rtol=1e-12)
    np.testing.assert_allclose(k, [k_lo, np.sqrt(k_lo * k_hi), k_hi], rtol=1e-12)
    u = np.linspace(-1, 1, 21)
    np.testing.assert_allclose(cfg.actions(*cfg.gains(u, u)), [u, u], atol=1e-12)
    assert np.all(b > 0) and np.all(k > 0)
    with pytest.raises(ValueError, match="outside the action's range"):
        cfg.actions(np.array([b_hi * 1.01]), np.array([k_lo]))


def test_block_transition_equals_the_augmented_exponential():
    """admittance.zoh_transition (block structure) against scipy's expm of the full 9 x 9 augmented matrix."""
    rng = np.random.default_rng(3)
    for scale in (1e-3, 0.5, 8.0, 60.0):
        A, G = rng.normal(size=(6, 6)) * scale, rng.normal(size=(6, 3)) * scale
        aug = np.zeros((9, 9))
        aug[:6, :6], aug[:6, 6:] = A, G
        E = expm(aug)
        Phi, Gamma = admittance.zoh_transition(A, G, 12)
        np.testing.assert_allclose(Phi, E[:6, :6], rtol=1e-10, atol=1e-11 * np.abs(E).max())
        np.testing.assert_allclose(Gamma, E[:6, 6:], rtol=1e-10, atol=1e-11 * np.abs(E).max())
