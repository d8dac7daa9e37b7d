"""The FRF estimator on a synthetic linear loop with a known answer, and the models it is
compared with: a sampled mass-damper (and a two-mass axis) under a PD loop, a multisine added
at its input and white noise at the force, the closed-loop indirect estimate against the
exact discrete response."""
import math

import numpy as np
import pytest
from scipy.linalg import expm

from xytable_analysis.frf import _zoh, compare, estimate, fit_rigid, fit_two_mass, \
    rigid_response, TwoMass

DT = 0.005


def _closed_loop(a, b, h, excitation, noise_n, kp, kd, seed=0):
    """Simulate x_(k+1) = Phi x_k + Gam u_k, y_k = H x_k with u_k = PD of y up to k-1 (one
    sample of computation delay, as the rig's contract) + r_k, the force disturbed by white
    noise; returns (y, u)."""
    phi, gam = _zoh(a, b, DT)
    rng = np.random.default_rng(seed)
    n = len(excitation)
    x = np.zeros(a.shape[0])
    y, u = np.zeros(n), np.zeros(n)
    last = 0.0
    cmd = 0.0
    for k in range(n):
        y[k] = h @ x
        u[k] = cmd                                   # computed at k - 1
        x = phi @ x + gam * (u[k] + noise_n * rng.standard_normal())
        cmd = -kp * y[k] - kd * (y[k] - last) / DT + excitation[k + 1 if k + 1 < n else k]
        last = y[k]
    return y, u


def _multisine(n, lines, rms, seed=1):
    rng = np.random.default_rng(seed)
    k = np.arange(n)
    sig = sum(np.cos(2 * np.pi * l * k / n + rng.uniform(0, 2 * np.pi)) for l in lines)
    return sig * rms / sig.std()


def test_the_indirect_estimate_recovers_a_sampled_mass_damper():
    m, c = 4.3, 10.0
    a = np.array([[0.0, 1.0], [0.0, -c / m]])
    b = np.array([0.0, 1.0 / m])
    n, lines = 400, list(range(3, 120, 2))
    period = _multisine(n, lines, 6.0)
    r = np.tile(period, 40)
    y, u = _closed_loop(a, b, np.array([1.0, 0.0]), r, 1.5, 1500.0, 100.0)
    starts = [s for s in range(n, len(r) - n, n)]
    res = estimate(y, u, r, starts, n, lines, DT)
    truth = rigid_response(m, c, DT, res.freqs_hz)
    cmp = compare(res, truth, 0.9, (2.0, 40.0))
    assert cmp['lines'] == cmp['lines_in_band'] > 20
    assert cmp['max_db'] < 0.5 and cmp['max_deg'] < 3.0, cmp
    fit = fit_rigid(res)
    assert fit['mass_kg'] == pytest.approx(m, rel=0.02)


def test_the_estimate_ignores_a_block_s_phase_and_the_noise_average():
    """Blocks that start anywhere in the period give the same answer (each in its own
    phase); with noise only, the coherence falls to ~1/blocks."""
    m, c = 4.3, 10.0
    a = np.array([[0.0, 1.0], [0.0, -c / m]])
    b = np.array([0.0, 1.0 / m])
    n, lines = 400, list(range(3, 80, 2))
    r = np.tile(_multisine(n, lines, 6.0), 30)
    y, u = _closed_loop(a, b, np.array([1.0, 0.0]), r, 0.5, 1500.0, 100.0)
    aligned = estimate(y, u, r, list(range(n, len(r) - n, n)), n, lines, DT)
    shifted = estimate(y, u, r, list(range(n + 137, len(r) - n, n)), n, lines, DT)
    np.testing.assert_allclose(np.abs(shifted.response / aligned.response), 1.0, atol=0.03)
    y0, u0 = _closed_loop(a, b, np.array([1.0, 0.0]), 0 * r, 0.5, 1500.0, 100.0)
    noise = estimate(y0 + 1e-9, u0, r, list(range(n, len(r) - n, n)), n, lines, DT)
    assert np.median(noise.coherence) < 0.2


def test_a_two_mass_axis_is_fitted_at_its_resonance_and_damping():
    model = TwoMass(4.3, 0.45, 12.0, 0.1, 5.0, 5.0)
    a, b, h = model.matrices('motor')
    n, lines = 800, list(range(5, 240, 4))
    r = np.tile(_multisine(n, lines, 5.0), 20)
    y, u = _closed_loop(a, b, h, r, 0.5, 1500.0, 100.0)
    res = estimate(y, u, r, list(range(n, len(r) - n, n)), n, lines, DT)
    np.testing.assert_allclose(np.abs(res.response / model.response(DT, res.freqs_hz)), 1.0,
                               atol=0.05)
    fit = fit_two_mass(res)
    assert fit['resonance_hz'] == pytest.approx(12.0, rel=0.01)
    assert fit['damping_ratio'] == pytest.approx(0.1, rel=0.1)
    assert fit['mass_kg'] == pytest.approx(4.3, rel=0.03)


def test_the_zoh_model_is_the_exact_sampled_axis():
    """rigid_response against the z-transform of the sampled double integrator (no damping):
    P(z) = T^2 (z + 1) / (2 m (z - 1)^2)."""
    m = 2.0
    f = np.array([1.0, 7.0, 31.0])
    z = np.exp(1j * 2 * math.pi * f * DT)
    exact = DT * DT * (z + 1) / (2 * m * (z - 1) ** 2)
    np.testing.assert_allclose(rigid_response(m, 1e-12, DT, f), exact, rtol=1e-6)
    phi, gam = _zoh(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([0.0, 1.0 / m]), DT)
    np.testing.assert_allclose(phi, expm(np.array([[0.0, DT], [0.0, 0.0]])))
    np.testing.assert_allclose(gam, [DT * DT / (2 * m), DT / m])
