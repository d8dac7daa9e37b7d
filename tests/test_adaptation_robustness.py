"""Projection and leakage keep the estimates bounded where plain adaptation drifts.

A persistently disturbed, poorly exciting task (a 2 mm circle at 0.5 rad/s under the full
torque ripple): plain Slotine-Li adaptation lets the periodic-friction estimates wander far
beyond any physical value; the robustness options bound them.
"""
import numpy as np
import pytest
from xytable_bringup.engine.headless import run_headless
from xytable_control.adaptation import parameter_bounds
from xytable_control.settings import controller_config_from_params, default_controller_params

POOR_EXCITATION = {'radius_m': 0.002, 'omega_rad_s': 0.5, 'cycles': 20}
B_P_X = 12.5   # the periodic friction amplitude of x [N] (Table 2): |a_p1|, |a_p2| <= b_p
PERIODIC_X = [4, 5, 12, 13]
# The paper's loop (commanded Kalman input, estimated-velocity friction switch, T_a = 1 s,
# one gain per parameter):
# with the defaults of docs/adaptation/report.md the drift is smaller (measured 2.7 b_p here),
# the demonstration weaker; the robustness options are the same for both loops.
LOOP = {'kalman.input': 'commanded', 'friction_switch': 'estimate',
        'adaptation.convergence_time_s': 1.0, 'adaptation.gain': 'diagonal'}


@pytest.fixture(scope='module')
def plain():
    return run_headless(dict(LOOP), trajectory_overrides=POOR_EXCITATION, seed=2)


def test_plain_adaptation_drifts(plain):
    assert np.abs(plain.theta[:, PERIODIC_X]).max() > 5 * B_P_X


def test_leakage_bounds_the_estimates(plain):
    r = run_headless({**LOOP, 'adaptation.leakage_per_s': 5.0}, trajectory_overrides=POOR_EXCITATION, seed=2)
    assert np.abs(r.theta[:, PERIODIC_X]).max() < 2 * B_P_X
    assert np.abs(r.theta).max() < 0.5 * np.abs(plain.theta).max()


def test_projection_keeps_every_estimate_in_its_bounds():
    over = {**LOOP, 'adaptation.projection': True, 'adaptation.projection_factor': 2.0}
    r = run_headless(over, trajectory_overrides=POOR_EXCITATION, seed=2)
    p = default_controller_params()
    p.update(over)
    lo, hi = parameter_bounds(controller_config_from_params(p))
    assert np.all(r.theta >= np.array(lo) - 1e-12) and np.all(r.theta <= np.array(hi) + 1e-12)
    assert np.abs(r.theta[:, PERIODIC_X]).max() <= 2 * B_P_X + 1e-9


def test_robustness_options_are_off_by_default():
    cfg = controller_config_from_params(default_controller_params())
    assert not cfg.projection and cfg.leakage_per_s == 0.0 and cfg.dead_zone_mps == 0.0
    assert not cfg.freeze_on_saturation
