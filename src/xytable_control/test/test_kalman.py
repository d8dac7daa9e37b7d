"""Kalman filter: steady-state gain against an independent DARE solution; prediction behaviour."""
import numpy as np
import pytest
from xytable_control.kalman import (constant_acceleration_model, constant_velocity_model,
                                    steady_state_gain, SteadyStateKalman)


def dare_hamiltonian(a, h, q, r):
    """Prediction covariance of the DARE via the stable invariant subspace of the symplectic
    matrix (Laub's method), written independently of the Riccati iteration under test."""
    n = a.shape[0]
    c = h.reshape(1, n)
    w, v = np.linalg.eig(_dual_symplectic(a, c, q, r))
    stable = v[:, np.abs(w) < 1.0]
    x1, x2 = stable[:n], stable[n:]
    return np.real(x2 @ np.linalg.inv(x1))


def _dual_symplectic(a, c, q, r):
    """Symplectic matrix of the control DARE for (A^T, C^T, Q, R)."""
    n = a.shape[0]
    b = c.T
    g = b @ b.T / r
    at = a.T
    ainv = np.linalg.inv(at)
    return np.block([[at + g @ ainv.T @ q, -g @ ainv.T], [-ainv.T @ q, ainv.T]])


@pytest.mark.parametrize('build,noise', [(constant_velocity_model, 5.0),
                                         (constant_acceleration_model, 200.0)])
def test_steady_state_gain_solves_the_dare(build, noise):
    m = build(0.005, 4.3, noise, 1.63e-5 / np.sqrt(12))
    gain, p = steady_state_gain(m)
    p_ref = dare_hamiltonian(m.A, m.H, m.Q, m.R)
    np.testing.assert_allclose(p, p_ref, rtol=1e-6, atol=1e-18)
    s = m.H @ p_ref @ m.H + m.R
    np.testing.assert_allclose(gain, p_ref @ m.H / s, rtol=1e-6)


def _track_constant_acceleration(kf, dt, acc, n=400):
    """Feed z_k = acc t_k^2 / 2 (no force input); the prediction error at t_n [m]."""
    for k in range(n):
        t = k * dt
        kf.correct(0.5 * acc * t * t)
        kf.predict(0.0)
    t1 = n * dt
    return 0.5 * acc * t1 * t1 - kf.position_m


def test_ca_model_predicts_constant_acceleration_without_lag():
    """The ca model's state holds the unknown acceleration: its prediction error vanishes,
    far below its own prediction noise (the steady-state covariance, sqrt P_qq)."""
    dt, mass, acc = 0.005, 4.3, 2.5
    kf = SteadyStateKalman(constant_acceleration_model(dt, mass, 200.0, 1e-7), 0.0)
    err = _track_constant_acceleration(kf, dt, acc)
    assert abs(err) < 1e-6 * np.sqrt(kf.covariance[0, 0]), err
    assert kf.velocity_mps == pytest.approx(acc * 400 * dt, rel=1e-9)


def test_cv_model_lags_an_unknown_acceleration_by_the_bias_its_gain_predicts():
    """The cv model's prediction error under a constant unknown acceleration settles where
    its own gain puts it: e = A (I - L H) e + d, d = [acc dt^2 / 2, acc dt] the model
    mismatch per sample, so e = (I - A (I - L H))^-1 d. The bias the ca model removes."""
    dt, mass, acc = 0.005, 4.3, 2.5
    m = constant_velocity_model(dt, mass, 5.0, 1e-7)
    kf = SteadyStateKalman(m, 0.0)
    err = _track_constant_acceleration(kf, dt, acc, n=2000)
    closed = m.A @ (np.eye(2) - np.outer(kf.gain, m.H))
    bias = np.linalg.solve(np.eye(2) - closed, [0.5 * acc * dt * dt, acc * dt])[0]
    assert err == pytest.approx(bias, rel=1e-6)
    assert bias > 0.25 * np.sqrt(kf.covariance[0, 0])     # visible against its own noise


def test_known_force_is_used_in_the_prediction():
    dt, mass = 0.005, 10.0
    kf = SteadyStateKalman(constant_acceleration_model(dt, mass, 200.0, 1e-7), 0.0)
    kf.correct(0.0)
    kf.predict(100.0)     # 10 m/s^2 over one sample
    assert kf.velocity_mps == pytest.approx(10.0 * dt)
    assert kf.position_m == pytest.approx(0.5 * 10.0 * dt * dt)
