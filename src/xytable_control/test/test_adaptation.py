"""The adaptation gains: the diagonal rule and the covariance gain (adaptation.py)."""
import math

import pytest

from xytable_control.adaptation import (adaptation_gains, axis_indices, COVARIANCE_BOUND,
                                        covariance_start, covariance_step, NONZERO)
from xytable_control.settings import controller_config_from_params, default_controller_params


def _cfg(**kw):
    p = default_controller_params()
    p.update({'mode': 'adaptive', 'initial_fraction': 0.0, **kw})
    return controller_config_from_params(p)


def test_the_covariance_gain_starts_as_the_rule():
    cfg = _cfg()
    gains = adaptation_gains(cfg)
    scales, starts, diag = covariance_start(cfg, gains)
    for axis in (0, 1):
        for j, i in enumerate(axis_indices(axis)):
            assert scales[axis] * starts[axis][j][j] == pytest.approx(gains[i], rel=1e-12)
            assert diag[axis][j] == starts[axis][j][j]
    # one step with a negligible forgetting: theta moves as with the rule, gamma_i y_i s
    P = [row[:] for row in starts[0]]
    y = [1.5, 1.0, 0.3, 0.2, -0.4, 0.0, 0.0, 0.0, 0.0]
    step = covariance_step(P, diag[0], y, NONZERO[0], 1e-12)
    for j, i in enumerate(axis_indices(0)):
        assert scales[0] * step[j] == pytest.approx(gains[i] * y[j], rel=1e-6, abs=1e-12)


def test_the_covariance_stays_symmetric_and_bounded_without_excitation():
    cfg = _cfg(sample_rate_hz=200.0)
    _, starts, diag = covariance_start(cfg, adaptation_gains(cfg))
    P, p0 = [row[:] for row in starts[1]], diag[1]
    # a table at rest: the same regressor row every sample excites one direction only;
    # without the bound the forgetting would let P grow as e^(t / memory)
    y = [0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0]
    for _ in range(20000):                           # 100 s at 200 Hz, memory 0.5 s
        covariance_step(P, p0, y, NONZERO[0], 0.005 / 0.5)
    for i in range(9):
        assert P[i][i] <= COVARIANCE_BOUND * p0[i] * (1 + 1e-9)
        for j in range(9):
            assert P[i][j] == P[j][i] and math.isfinite(P[i][j])


def test_explicit_gains_with_the_covariance_gain_are_refused():
    with pytest.raises(ValueError, match='adaptation.gain'):
        _cfg(**{'adaptation.gain': 'covariance', 'adaptation.gains': ','.join(['1'] * 18)})
    with pytest.raises(ValueError, match='adaptation.gain'):
        _cfg(**{'adaptation.gain': 'normalised'})
