"""The compiled headless loop (numba) against the pure-Python reference cores: bit for bit."""
import numpy as np
import pytest

from xytable_bringup.engine.headless import run_headless

CASES = {
    'adaptive from 0 %': ({'initial_fraction': 0.0}, {}),
    'pd': ({'mode': 'pd'}, {}),
    'fixed full': ({'mode': 'fixed', 'initial_fraction': 1.0}, {}),
    'coulomb adaptive, one set': ({'friction_model': 'coulomb', 'direction_dependent': False}, {}),
    'viscous, projection, dead zone': ({'friction_model': 'viscous', 'adaptation.projection': True,
                                        'adaptation.dead_zone_mps': 0.002}, {}),
    'leakage, freeze on saturation': ({'adaptation.leakage_per_s': 2.0, 'initial_fraction': 0.5,
                                       'adaptation.freeze_on_saturation': True,
                                       'da_max': 300, 'da_min': -300}, {}),
    'cv Kalman, adapted mass, 30 % heavier rig': ({'kalman.model': 'cv',
                                                   'kalman.mass_source': 'adapted'},
                                                  {'x.mass_kg': 60.0, 'y.mass_kg': 52.0}),
    'net Kalman input, reference switch, fixed': ({'mode': 'fixed', 'initial_fraction': 1.0,
                                                   'kalman.input': 'net',
                                                   'friction_switch': 'reference'}, {}),
    'net Kalman input, estimate switch, adaptive': ({'kalman.input': 'net',
                                                     'friction_switch': 'estimate'}, {}),
    'commanded input, reference switch, adaptive': ({'kalman.input': 'commanded',
                                                     'friction_switch': 'reference'}, {}),
    'no friction model, sticky rig': ({'friction_model': 'none', 'mode': 'fixed'},
                                      {'x.coulomb_pos_n': 80.0, 'y.viscous_neg_nspm': 0.0}),
    'covariance gain from 0 %': ({'adaptation.gain': 'covariance', 'initial_fraction': 0.0}, {}),
    'covariance gain, short memory (bound), leakage, projection, one set, coulomb':
        ({'adaptation.gain': 'covariance', 'adaptation.covariance_memory_s': 0.1,
          'adaptation.leakage_per_s': 0.5, 'adaptation.projection': True,
          'direction_dependent': False, 'friction_model': 'coulomb'}, {}),
}


def _same(a, b):
    for name in ('error_meas_m', 'error_true_m', 'theta', 'da', 'prediction_error_m', 'cycle',
                 'phase'):
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape, name
        assert np.array_equal(x, y, equal_nan=True), (name, np.nanmax(np.abs(x - y)))


@pytest.mark.parametrize('case', CASES)
def test_compiled_loop_is_bit_identical(case):
    ctl, plant = CASES[case]
    kw = dict(controller_overrides=ctl, trajectory_overrides={'cycles': 2}, seed=7,
              plant_overrides=plant)
    _same(run_headless(**kw), run_headless(engine='numba', **kw))


@pytest.mark.parametrize('rate,ripple', [(100.0, True), (1000.0, False), (2000.0, True)])
def test_compiled_loop_across_rates(rate, ripple):
    kw = dict(trajectory_overrides={'cycles': 1}, seed=11, ripple=ripple, sample_rate_hz=rate)
    _same(run_headless(**kw), run_headless(engine='numba', **kw))


def test_non_finite_output_is_the_same_safe_stop(tmp_path):
    """A parameter vector so large that the force overflows: both engines command zero
    current with NaN estimates, from the same samples on."""
    from xytable_control.friction_model import parameter_names
    from xytable_control.param_files import save_parameter_vector
    path = str(tmp_path / 'huge.yaml')
    save_parameter_vector(path, [1e308] * 18, parameter_names(), {})
    kw = dict(controller_overrides={'initial_parameters_file': path, 'mode': 'fixed'},
              trajectory_overrides={'cycles': 1}, seed=3)
    a, b = run_headless(**kw), run_headless(engine='numba', **kw)
    assert np.isnan(a.prediction_error_m).any()       # the case reaches the safe output
    assert (a.da == 0).all()
    _same(a, b)


def test_unknown_engine_is_refused():
    with pytest.raises(ValueError, match='engine'):
        run_headless(engine='fortran')
