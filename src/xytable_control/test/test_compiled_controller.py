"""The compiled engine (CompiledController) against the reference XYTableController: bit for
bit, method by method, over the configurations the law has, on one scripted sequence of
samples with gaps, bursts, holds, a non-finite result and a retune."""
import math
import random

import numpy as np
import pytest

from xytable_control.compiled import (CompiledController, default_engine, ENGINES,
                                      make_controller, numba_available)
from xytable_control.controller import XYTableController
from xytable_control.friction_model import parameter_names
from xytable_control.param_files import save_parameter_vector
from xytable_control.settings import (controller_config_from_params, default_controller_params,
                                      default_trajectory_params, retuned, safety_from_params,
                                      trajectory_params_from_params)
from xytable_control.trajectory import reference_at, start_position

pytestmark = pytest.mark.skipif(not numba_available(), reason='numba is not installed')

CASES = {
    'adaptive from 0 %': {'initial_fraction': 0.0},
    'pd': {'mode': 'pd'},
    'fixed, net input, reference switch': {'mode': 'fixed', 'initial_fraction': 1.0,
                                           'kalman.input': 'net', 'friction_switch': 'reference'},
    'coulomb, one set': {'friction_model': 'coulomb', 'direction_dependent': False},
    'projection, dead zone, leakage, freeze': {
        'adaptation.projection': True, 'adaptation.dead_zone_mps': 0.002,
        'adaptation.leakage_per_s': 2.0, 'adaptation.freeze_on_saturation': True,
        'da_max': 300, 'da_min': -300},
    'cv Kalman, adapted mass': {'kalman.model': 'cv', 'kalman.mass_source': 'adapted',
                                'initial_fraction': 1.0},
    'covariance gain': {'adaptation.gain': 'covariance', 'initial_fraction': 0.0},
    'covariance, short memory, one set, projection': {
        'adaptation.gain': 'covariance', 'adaptation.covariance_memory_s': 0.1,
        'adaptation.projection': True, 'direction_dependent': False,
        'adaptation.leakage_per_s': 0.5},
}


def _pair(over):
    p = default_controller_params()
    p.update(over)
    cfg = controller_config_from_params(p)
    return XYTableController(cfg), make_controller(controller_config_from_params(p), 'compiled'), p


class _Mass:
    """A frictionless mass per axis under the commanded force (closes the loop, so that the
    law runs where it is meant to: near the reference, with finite estimates)."""

    def __init__(self, cfg, start):
        self.cal = cfg.calibration
        self.mass = [n.mass_kg for n in cfg.nominal]
        self.q, self.v, self.force = list(start), [0.0, 0.0], [0.0, 0.0]

    def counts(self):
        return tuple(int(round((self.q[a] - c.encoder_offset_m) / c.encoder_scale_m_per_count))
                     for a, c in enumerate(self.cal))

    def step(self, dt):
        for a in (0, 1):
            self.q[a] += dt * self.v[a]
            self.v[a] += dt * self.force[a] / self.mass[a]

    def command(self, da):
        self.force = [da[a] / c.da_gain_counts_per_n for a, c in enumerate(self.cal)]


def _script(n: int, seed: int, dt: float = 1e-3):
    """(kind, reference at t_(k+1)) per sample: the circle task, with gaps, bursts and holds
    mixed in."""
    rng = random.Random(seed)
    traj = trajectory_params_from_params(default_trajectory_params())
    steps = []
    for k in range(n):
        roll = rng.random()
        kind = ('bridge' if roll < 0.03 else 'observe' if roll < 0.06 else
                'hold_counts' if roll < 0.08 else 'hold' if roll < 0.09 else
                'no_adapt' if roll < 0.12 else 'step')
        steps.append((kind, reference_at(traj, (k + 1) * dt)))
    return steps, start_position(traj)


def _same(a, b, what):
    assert type(a) is type(b) or {type(a), type(b)} <= {int, float}, what
    if isinstance(a, float) and math.isnan(a):
        assert math.isnan(b), what
    else:
        assert a == b, what


def _compare(ref, cmp, label):
    for i, (x, y) in enumerate(zip(ref.theta, cmp.theta)):
        _same(float(x), float(y), f'{label}: theta[{i}]')
    for axis in (0, 1):
        for i, (x, y) in enumerate(zip(ref.filters[axis].x, cmp.filters[axis].x)):
            _same(x, y, f'{label}: Kalman state [{axis}][{i}]')
    if ref.cfg.adaptation_gain == 'covariance':
        for axis in (0, 1):
            assert np.array_equal(np.array(ref.covariance[axis], dtype=float),
                                  cmp.covariance[axis], equal_nan=True), f'{label}: P[{axis}]'


def _outputs_equal(a, b, label):
    if a is None or b is None:
        assert a is b, label
        return
    for field in ('da', 'force_n', 'saturated', 'position_measured_m', 'position_estimate_m',
                  'velocity_estimate_mps', 's_mps'):
        for x, y in zip(getattr(a, field), getattr(b, field)):
            _same(x, y, f'{label}: {field}')
    assert a.ok == b.ok, label


def _drive(ref, cmp, params, script):
    """Both controllers through the script, compared after every sample; returns how many
    samples ended with finite estimates."""
    steps, start = script
    table = _Mass(ref.cfg, start)
    finite = 0
    for k, (kind, r) in enumerate(steps):
        label = f'sample {k} ({kind})'
        counts = table.counts()
        if k == len(steps) // 2:            # a retune between two samples
            cfg, _ = retuned(ref.cfg, safety_from_params(params),
                             {'omega_c_rad_s': 1.5 * ref.cfg.omega_c_rad_s})
            ref.retune(cfg)
            cmp.retune(cfg)
        if kind == 'bridge':                # this sample never arrived
            ref.bridge(1)
            cmp.bridge(1)
        elif kind == 'observe':
            ref.observe(counts)
            cmp.observe(counts)
        elif kind in ('hold_counts', 'hold'):
            arg = counts if kind == 'hold_counts' else None
            _outputs_equal(ref.hold(arg), cmp.hold(arg), label)
            table.command((0, 0))
        else:
            defer = k % 2 == 0
            outs = [c.update(counts, r.position, r.velocity, r.acceleration,
                             adapt=kind == 'step', defer_adaptation=defer) for c in (ref, cmp)]
            _outputs_equal(*outs, label)
            table.command(outs[0].da)
            if defer:
                ref.adapt_deferred()
                cmp.adapt_deferred()
        _compare(ref, cmp, label)
        finite += all(math.isfinite(v) for v in ref.theta)
        table.step(ref.cfg.sample_period_s)
    return finite


@pytest.mark.parametrize('case', CASES)
def test_compiled_controller_is_bit_identical(case):
    ref, cmp, params = _pair(CASES[case])
    assert isinstance(cmp, CompiledController) and cmp.first_call_s >= 0.0
    finite = _drive(ref, cmp, params, _script(1500, seed=len(case), dt=ref.cfg.sample_period_s))
    assert finite >= 500          # compared on finite numbers (the toy table may go unstable)


def test_a_non_finite_result_is_the_same_safe_output(tmp_path):
    path = str(tmp_path / 'huge.yaml')
    save_parameter_vector(path, [1e308] * 18, parameter_names(), {})
    ref, cmp, params = _pair({'initial_parameters_file': path, 'mode': 'fixed'})
    steps, _start = _script(50, seed=3)
    outs = []
    counts = (0, 0)
    for kind, r in steps:
        a = ref.update(counts, r.position, r.velocity, r.acceleration)
        b = cmp.update(counts, r.position, r.velocity, r.acceleration)
        _outputs_equal(a, b, kind)
        outs.append(a.ok)
    assert not any(outs)                  # the case reaches the safe output
    _compare(ref, cmp, 'after')


def test_engine_choice():
    assert ENGINES == ('python', 'compiled')
    assert default_engine() == 'compiled'         # numba is present (this module's skip)
    cfg = controller_config_from_params(default_controller_params())
    assert type(make_controller(cfg, 'python')) is XYTableController
    with pytest.raises(ValueError, match='engine'):
        make_controller(cfg, 'fortran')
