"""The controller's linear part C(z) (linear_loop) against the controller core itself, driven
by a small sinusoid with a fine encoder and converter (so that rounding does not matter); and
the margins of a loop with a known answer."""
import math

import numpy as np
import pytest

from xytable_control.controller import XYTableController
from xytable_control.linear_loop import controller_response, margins
from xytable_control.settings import controller_config_from_params, default_controller_params


def _config(mode):
    p = default_controller_params()
    p.update({'mode': mode, 'friction_model': 'none', 'initial_fraction': 1.0,
              'calibration.y.encoder_scale_m_per_count': 1e-9,
              'calibration.y.encoder_offset_m': 0.0,
              'calibration.y.da_gain_counts_per_n': 1000.0, 'da_min': -32768, 'da_max': 32767})
    return controller_config_from_params(p)


@pytest.mark.parametrize('mode', ['pd', 'fixed'])
def test_c_of_z_is_the_controller_core_around_a_trajectory(mode):
    cfg = _config(mode)
    dt = cfg.sample_period_s
    n, line = 800, 37                       # 800 samples, bin 37: 9.25 Hz at 200 Hz
    k = np.arange(4 * n)
    y = 1e-4 * np.sin(2 * np.pi * line * k / n)
    ctrl = XYTableController(cfg, (0.0, 0.0))
    u = np.zeros(len(k) + 1)
    for i, yi in enumerate(y):
        out = ctrl.update((0, int(round(yi / 1e-9))), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0))
        u[i + 1] = out.force_n[1]           # the force applied over [t_(i+1), t_(i+2))
    sel = slice(2 * n, 3 * n)               # steady state
    ratio = np.fft.rfft(u[:-1][sel])[line] / np.fft.rfft(y[sel])[line]
    c = controller_response(cfg, 1, [line / (n * dt)])[0]
    assert ratio == pytest.approx(c, rel=2e-3)


def test_margins_of_a_known_loop():
    """L = w_c / (j w) e^(-j w tau): crossover at w_c, phase margin 90 - w_c tau [deg]."""
    f = np.linspace(1.0, 50.0, 2000)
    w = 2 * np.pi * f
    wc, tau = 2 * np.pi * 8.0, 0.01
    loop = wc / (1j * w) * np.exp(-1j * w * tau)
    m = margins(f, loop)
    assert m['crossover_hz'] == pytest.approx(8.0, rel=1e-3)
    assert m['phase_margin_deg'] == pytest.approx(90.0 - math.degrees(wc * tau), abs=0.1)
    assert m['modulus_margin'] == pytest.approx(np.min(np.abs(1 + loop)))
