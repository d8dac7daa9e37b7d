"""The Slotine-Li controller core: design rule, modes, regressor, adaptation, safe output."""
import math

import pytest
from xytable_control.controller import XYTableController
from xytable_control.adaptation import adaptation_gains, initial_estimate
from xytable_control.friction_model import (class_mask, friction_force, friction_index,
                                            nominal_vector, parameter_names)
from xytable_control.settings import controller_config_from_params, default_controller_params


def cfg(**over):
    p = default_controller_params()
    p.update(over)
    return controller_config_from_params(p)


def test_design_rule_of_section_3_3():
    c = cfg()
    for axis, mass in ((0, 46.5), (1, 4.3)):
        kv = c.kv(axis)
        assert c.lambda_per_s * kv == pytest.approx((4 * 2 * math.pi) ** 2 * mass)
        assert kv == pytest.approx(2 * 0.7 * 4 * 2 * math.pi * mass)
    assert c.lambda_per_s * c.kv(1) == pytest.approx(2716, rel=1e-3)   # the paper's number


def test_parameter_layout_has_18_entries():
    names = parameter_names()
    assert len(names) == 18 and names[0] == 'theta_1_x_kg' and names[1] == 'theta_2_y_kg'
    assert names[friction_index(1, False)] == 'y_a_c_neg'
    assert sum(class_mask('full')) == 18 and sum(class_mask('coulomb')) == 6


def test_modes_and_initial_estimates():
    assert initial_estimate(cfg(mode='pd')) == [0.0] * 18
    assert adaptation_gains(cfg(mode='pd')) == [0.0] * 18
    assert adaptation_gains(cfg(mode='fixed', initial_fraction=1.0)) == [0.0] * 18
    nom = nominal_vector(*cfg().nominal)
    th = initial_estimate(cfg(mode='fixed', initial_fraction=0.8))
    assert th == pytest.approx([0.8 * v for v in nom])
    th = initial_estimate(cfg(mode='fixed', initial_fraction=1.0, friction_model='coulomb'))
    assert th[friction_index(0, True) + 1] == 0.0 and th[friction_index(0, True)] == 45.0


def test_gain_rule_gives_the_convergence_time():
    c = cfg(**{'adaptation.convergence_time_s': 2.0})
    g = adaptation_gains(c)
    # gamma * E[Y^2] / K_v = 1 / T_a for the inertia of y
    assert g[1] * c.design_accel_rms_mps2 ** 2 / c.kv(1) == pytest.approx(0.5)
    assert g[friction_index(1, True)] * 0.5 / c.kv(1) == pytest.approx(0.5)


def test_regressor_reproduces_the_nominal_friction_law():
    c = cfg()
    th = nominal_vector(*c.nominal)
    for axis, nom in enumerate(c.nominal):
        for q in (0.61, 0.8, 0.97):
            for dq in (0.3, -0.3):
                d = 1.0 if dq > 0 else -1.0
                phi = nom.periodic_phase_pos_rad if d > 0 else nom.periodic_phase_neg_rad
                b = nom.periodic_pos_n if d > 0 else nom.periodic_neg_n
                a_c = nom.coulomb_pos_n if d > 0 else nom.coulomb_neg_n
                expected = d * (a_c + b * math.sin(nom.periodic_freq_radpm * q + phi)) + \
                    (nom.viscous_pos_nspm if d > 0 else nom.viscous_neg_nspm) * dq
                assert friction_force(th, axis, q, dq, nom.periodic_freq_radpm) == pytest.approx(expected)


def test_adaptation_reduces_a_known_parameter_error():
    """A unit-mass-like plant with known dynamics: the estimate moves towards the truth.

    The diagonal gain (one per parameter): on this weak excitation (0.1 m at 2 rad/s, 36x less
    mean-square acceleration than the design task) the covariance gain raises the inertia's
    gain to its bound and the estimate passes the truth within the 10 s (measured 6.8 kg at
    10 s against 4.3; the diagonal gain reaches 4.2 then and 5.1 at 20 s: the plant's
    friction switches on the true velocity, the controller's on the reference)."""
    c = cfg(mode='adaptive', initial_fraction=0.5, friction_model='coulomb',
            direction_dependent=False, **{'adaptation.gain': 'diagonal'})
    ctrl = XYTableController(c, initial_position_m=(0.8, 0.8))
    true = nominal_vector(*c.nominal)
    dt = c.sample_period_s
    # ideal rig: exact states handed over as encoder counts (fine resolution), ideal force
    q = [0.8, 0.8]
    v = [0.0, 0.0]
    err0 = abs(ctrl.theta[friction_index(1, True)] - true[friction_index(1, True)])
    for k in range(2000):
        t = (k + 1) * dt
        w = 2.0
        ref = [(0.8 + 0.1 * math.sin(w * t),) * 2, (0.1 * w * math.cos(w * t),) * 2,
               (-0.1 * w * w * math.sin(w * t),) * 2]
        counts = [round((q[i] - c.calibration[i].encoder_offset_m) / c.calibration[i].encoder_scale_m_per_count)
                  for i in (0, 1)]
        out = ctrl.update(counts, *ref)
        for i in (0, 1):
            f = out.da[i] / c.calibration[i].da_gain_counts_per_n
            nom = c.nominal[i]
            fr = math.copysign(nom.coulomb_pos_n, v[i]) if v[i] != 0 else 0.0
            a = (f - fr) / nom.mass_kg
            v[i] += a * dt
            q[i] += v[i] * dt
    err1 = abs(ctrl.theta[friction_index(1, True)] - true[friction_index(1, True)])
    assert err1 < 0.3 * err0
    assert abs(ctrl.theta[1] - 4.3) < abs(0.5 * 4.3 - 4.3)


def test_non_finite_input_gives_the_safe_output():
    ctrl = XYTableController(cfg(), initial_position_m=(0.8, 0.8))
    out = ctrl.update((0, 0), (float('nan'), 0.8), (0.0, 0.0), (0.0, 0.0))
    assert not out.ok and out.da == (0, 0)


def test_output_saturates_to_the_converter_range():
    ctrl = XYTableController(cfg(mode='pd'), initial_position_m=(0.8, 0.8))
    c = ctrl.cfg
    counts = [round((0.8 - c.calibration[i].encoder_offset_m) / c.calibration[i].encoder_scale_m_per_count)
              for i in (0, 1)]
    out = ctrl.update(counts, (1.5, 0.1), (0.0, 0.0), (0.0, 0.0))
    assert out.da == (2047, -2048) and out.saturated == (True, True)


def test_bad_settings_are_named():
    with pytest.raises(ValueError, match='beta_c'):
        cfg(beta_c=-1.0)
    with pytest.raises(ValueError, match='friction_model'):
        cfg(friction_model='stribeck')
    with pytest.raises(ValueError, match='adaptation.gains'):
        cfg(**{'adaptation.gains': '1,2,3'})


@pytest.mark.parametrize('gain', ['diagonal', 'covariance'])
def test_deferred_adaptation_is_the_same_arithmetic(gain):
    """The node defers the parameter update until its setpoint is out: the outputs and the
    estimates are bit for bit those of the plain update, with the adapted Kalman mass too."""
    c = cfg(mode='adaptive', initial_fraction=0.0, **{'adaptation.gain': gain,
                                                     'kalman.mass_source': 'adapted'})
    plain, deferred = (XYTableController(c, initial_position_m=(0.8, 0.8)) for _ in range(2))
    for k in range(400):
        t = (k + 1) * c.sample_period_s
        ref = [(0.8 + 0.05 * math.sin(3 * t),) * 2, (0.15 * math.cos(3 * t),) * 2,
               (-0.45 * math.sin(3 * t),) * 2]
        counts = (k % 7 - 3, 3 - k % 5)
        a = plain.update(counts, *ref)
        b = deferred.update(counts, *ref, defer_adaptation=True)
        if k % 3:
            deferred.adapt_deferred()      # else the next update runs it first
        assert a == b
    deferred.adapt_deferred()
    assert plain.theta == deferred.theta
