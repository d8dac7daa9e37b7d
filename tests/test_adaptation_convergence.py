"""The full 18-parameter, direction-dependent adaptation converges to the true parameters.

The paper's circle is persistently exciting for every term of eq. (4): each axis moves in both
directions over 40-80 rad of the periodic friction's phase, with a sinusoidal speed
(Coulomb against viscous) and acceleration (inertia). Without torque ripple, from 0 %, the
estimates must approach the emulator's Table 2 values (the controller's nominal model is
Table 2 too, checked in tests/test_nominal_model.py).
"""
import numpy as np
import pytest
from xytable_bringup.engine.headless import run_headless
from xytable_control.friction_model import friction_index, nominal_vector
from xytable_control.settings import controller_config_from_params, default_controller_params


@pytest.fixture(scope='module')
def converged():
    r = run_headless({'initial_fraction': 0.0}, {'cycles': 24}, ripple=False, seed=4)
    cfg = controller_config_from_params(default_controller_params())
    truth = np.asarray(nominal_vector(*cfg.nominal))
    # the mean over the last cycle: the estimates still ripple with the task
    on_path = r.phase == 1
    last = r.cycle == r.cycle[on_path].max()
    return np.mean(r.theta[last & on_path], axis=0), truth, r


def test_inertias_converge(converged):
    est, truth, _ = converged
    for axis in (0, 1):
        assert est[axis] == pytest.approx(truth[axis], rel=0.10), (axis, est[axis], truth[axis])


@pytest.mark.parametrize('positive', [True, False], ids=['positive', 'negative'])
@pytest.mark.parametrize('axis', [0, 1], ids=['x', 'y'])
def test_direction_dependent_friction_converges(converged, axis, positive):
    est, truth, _ = converged
    i = friction_index(axis, positive)
    a_c, a_v, a_p1, a_p2 = est[i:i + 4]
    t_c, t_v, t_p1, t_p2 = truth[i:i + 4]
    # Coulomb + viscous as the characteristic the task sees: on x the viscous part (6 N s/m,
    # 2 N at the top speed next to 45 N of Coulomb) is barely excited and trades against a_c
    # (the paper's Section 4 observes the same), so the force-velocity line is what converges
    speeds = np.linspace(0.02, 0.36, 18)
    assert np.max(np.abs((a_c + a_v * speeds) - (t_c + t_v * speeds))) < 0.08 * t_c
    if axis == 1:                                     # y: each term on its own
        assert a_c == pytest.approx(t_c, rel=0.10) and a_v == pytest.approx(t_v, rel=0.20)
    amp, t_amp = np.hypot(a_p1, a_p2), np.hypot(t_p1, t_p2)
    assert amp == pytest.approx(t_amp, rel=0.30)
    phase_err = np.angle(np.exp(1j * (np.arctan2(a_p2, a_p1) - np.arctan2(t_p2, t_p1))))
    assert abs(phase_err) < 0.25                                     # rad


def test_tracking_reaches_the_fixed_nominal_floor(converged):
    _, _, r = converged
    last = r.cycle_stats()[-1]
    assert last['y_max_mm'] < 0.35 and last['x_max_mm'] < 0.35
