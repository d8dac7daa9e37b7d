"""Closed loop of the pure cores (no ROS): the paper's orders of magnitude."""
import numpy as np
import pytest
from xytable_bringup.engine.headless import run_headless


def cycle2(result):
    row = next(r for r in result.cycle_stats() if r['cycle'] == 2)
    return row


@pytest.fixture(scope='module')
def runs():
    cases = {
        'pd': {'mode': 'pd'},
        'coulomb': {'mode': 'fixed', 'initial_fraction': 1.0, 'friction_model': 'coulomb',
                    'direction_dependent': False},
        'viscous': {'mode': 'fixed', 'initial_fraction': 1.0, 'friction_model': 'viscous'},
        'full': {'mode': 'fixed', 'initial_fraction': 1.0},
        'full80': {'mode': 'fixed', 'initial_fraction': 0.8},
        'full80_adaptive': {'mode': 'adaptive', 'initial_fraction': 0.8},
        'unknown_adaptive': {'mode': 'adaptive', 'initial_fraction': 0.0},
    }
    return {k: run_headless(v, trajectory_overrides={'cycles': 2}, seed=3) for k, v in cases.items()}


def test_adaptive_full_beats_pd_by_an_order_of_magnitude(runs):
    pd, ad = cycle2(runs['pd']), cycle2(runs['unknown_adaptive'])
    assert pd['y_max_mm'] / ad['y_max_mm'] >= 10.0
    assert pd['x_max_mm'] / ad['x_max_mm'] >= 10.0


def test_each_friction_term_lowers_the_error(runs):
    y = [cycle2(runs[k])['y_max_mm'] for k in ('pd', 'coulomb', 'viscous', 'full')]
    assert y[0] > y[1] > y[2] > y[3]


def test_adaptation_from_80_percent_cuts_the_error(runs):
    assert cycle2(runs['full80'])['y_max_mm'] / cycle2(runs['full80_adaptive'])['y_max_mm'] > 2.5


def test_y_is_worse_than_x(runs):
    assert cycle2(runs['unknown_adaptive'])['y_max_mm'] > cycle2(runs['unknown_adaptive'])['x_max_mm']


# The loop kalman.py's measurements were made with: the paper's (commanded Kalman input,
# estimated-velocity friction switch, T_a = 1 s, the diagonal gain); docs/adaptation/report.md
# changed the defaults.
PAPER_LOOP = {'kalman.input': 'commanded', 'friction_switch': 'estimate',
              'adaptation.convergence_time_s': 1.0, 'adaptation.gain': 'diagonal'}


def test_ca_kalman_model_predicts_better_than_cv():
    err = {}
    for model, noise in (('ca', 200.0), ('cv', 5.0)):
        r = run_headless({**PAPER_LOOP, 'kalman.model': model, 'kalman.process_noise': noise},
                         trajectory_overrides={'cycles': 2}, seed=3)
        sel = (r.phase == 1) & (r.cycle == 2)
        err[model] = np.sqrt(np.mean(r.prediction_error_m[sel] ** 2))
    assert err['ca'] < 0.5 * err['cv']


def test_unknown_parameters_converge_with_the_rig_30_percent_heavier_than_nominal():
    """The controller's nominal masses (Table 2) are 30 % below the rig's: the 0 % scenario
    still converges with the default (nominal-mass) prediction, and the adapted-mass option is
    no worse on this well-excited task (kalman.py has the measurements)."""
    heavier = {'x.mass_kg': 46.5 * 1.3, 'y.mass_kg': 4.3 * 1.3}
    rows = {}
    for source in ('adapted', 'nominal'):
        r = run_headless({**PAPER_LOOP, 'initial_fraction': 0.0, 'kalman.mass_source': source},
                         {'cycles': 4}, seed=1, plant_overrides=heavier)
        rows[source] = r.cycle_stats()
    for c in rows.values():
        assert c[3]['y_max_mm'] < 0.15 * c[0]['y_max_mm'] and c[3]['y_max_mm'] < 0.8
        assert c[3]['x_max_mm'] < 0.4
    assert rows['adapted'][2]['y_max_mm'] <= rows['nominal'][2]['y_max_mm']
