"""The compiled nominal sample (sample_kernel.nominal_sample through fast_sample.NominalPath):
on a nominal sample the same setpoint bytes and controller state as the reference controller's
update with the setpoint packed by SetpointPacker; on anything else (each condition of
InputGate.decide, MotionSafety.check and the CDR decoder) nothing changed."""
import dataclasses
import math

import numpy as np
import pytest

from xytable_common.cdr import CdrLayout
from xytable_contract.codes import ENCODER_FAULT, ENCODER_OK
from xytable_control import conversions
from xytable_control.compiled import (CompiledController, NON_FINITE, NOT_NOMINAL, numba_available,
                                      STEPPED)
from xytable_control.controller import XYTableController
from xytable_control.settings import (controller_config_from_params, default_controller_params,
                                      default_trajectory_params, safety_from_params,
                                      trajectory_params_from_params)
from xytable_control.trajectory import reference_at

pytestmark = pytest.mark.skipif(not numba_available(), reason='numba is not installed')

PERIOD_NS = 1_000_000
FRAME = 'xytable'
ENCODER = (CdrLayout().add('i').add('I').add_string('table_frame').add('Q').add('I').add('i', 2)
           .add('B'))       # the emulator's layout (another frame_id than the controller's)


def _setup():
    p = default_controller_params()
    p['sample_rate_hz'] = 1000.0
    cfg = controller_config_from_params(p)
    from xytable_control.fast_sample import NominalPath
    compiled = CompiledController(cfg)
    ref = XYTableController(controller_config_from_params(p))
    path = NominalPath(compiled, FRAME, 1000)
    tp = trajectory_params_from_params(default_trajectory_params())
    points = [reference_at(tp, k * 1e-3) for k in range(400)]
    raw = conversions.reference_chunk_cdr(0, points, PERIOD_NS, 10_000, 0, FRAME)
    _period, _total, samples = conversions.decode_reference_chunk(raw)
    path.add_reference(samples, -1)
    return compiled, ref, path, points, safety_from_params(p)


def _counts(ctl, q):
    cal = ctl.cfg.calibration
    return tuple(int(round((q[a] - cal[a].encoder_offset_m) / cal[a].encoder_scale_m_per_count))
                 for a in (0, 1))


def _encoder(k, counts, status=ENCODER_OK, period=PERIOD_NS):
    return ENCODER.pack(k // 1000, (k % 1000) * 1_000_000, k, period, counts[0], counts[1],
                        status)


def _state(ctl):
    if isinstance(ctl, CompiledController):
        ks = ctl.ks
        return [a.copy() for a in (ks.kx, ks.theta, ks.force, ks.deferred, ks.out, ks.inp)]
    return None


def test_nominal_samples_give_the_reference_controllers_setpoints_and_state():
    compiled, ref, path, points, safety = _setup()
    packer = conversions.SetpointPacker(FRAME)
    for k in range(300):
        q = points[k].position
        # the table a little off the reference, so that the law and its adaptation work
        counts = _counts(ref, (q[0] - 2e-4 * math.sin(k / 30), q[1] + 1e-4))
        nxt = points[k + 1]
        if k == 0:           # the first sample is never nominal (nothing acted on yet)
            assert path.run(_encoder(k, counts), -1, PERIOD_NS, safety) == NOT_NOMINAL
            out_c = compiled.update(counts, nxt.position, nxt.velocity, nxt.acceleration,
                                    defer_adaptation=True)
        else:
            assert path.run(_encoder(k, counts), k - 1, PERIOD_NS, safety) == STEPPED
            assert path.res.tolist() == [k, k // 1000, (k % 1000) * 1_000_000, *counts]
            out_c = compiled.kernel_output(True)
        out_r = ref.update(counts, nxt.position, nxt.velocity, nxt.acceleration,
                           defer_adaptation=True)
        assert out_c == out_r
        if k:
            stamp = (k // 1000, (k % 1000) * 1_000_000)
            assert path.setpoint_cdr() == packer.pack(*stamp, k + 1, *out_r.da)
        compiled.adapt_deferred()
        ref.adapt_deferred()
        assert list(compiled.theta) == list(ref.theta)


def _not_nominal(path, compiled, raw, last, safety):
    before = _state(compiled)
    assert path.run(raw, last, PERIOD_NS, safety) == NOT_NOMINAL
    for a, b in zip(before, _state(compiled)):
        np.testing.assert_array_equal(a, b)


def test_every_other_sample_is_left_to_the_general_path_untouched():
    compiled, _ref, path, points, safety = _setup()
    on = _counts(compiled, points[10].position)
    compiled.update(on, points[10].position, points[10].velocity, points[10].acceleration)
    assert path.run(_encoder(11, on), 10, PERIOD_NS, safety) == STEPPED
    compiled.adapt_deferred()
    good = _encoder(12, on)
    cases = {
        'a repeat': (_encoder(11, on), 11),
        'older': (_encoder(5, on), 11),
        'a gap': (_encoder(13, on), 11),
        'fault': (_encoder(12, on, status=ENCODER_FAULT), 11),
        'finished': (_encoder(12, on, status=2), 11),
        'another period': (_encoder(12, on, period=2 * PERIOD_NS), 11),
        'beyond the reference': (_encoder(399, on), 398),
        'not little-endian CDR': (b'\x00\x00' + good[2:], 11),
        'too short': (good[:-1], 11),
        'empty': (b'', 11),
        'travel limit': (_encoder(12, (on[0] + 10 ** 5, on[1])), 11),
    }
    for name, (raw, last) in cases.items():
        _not_nominal(path, compiled, raw, last, safety)
    # the following error, and a re-entry's wider limits
    tight = safety.retuned(following_error_m=(1e-9, 1e-9))
    _not_nominal(path, compiled, _encoder(12, (on[0] + 50, on[1])), 11, tight)
    far = (on[0] + 10 ** 5, on[1])                 # beyond the travel limit
    q_far = tuple(compiled.counts_to_position(a, far[a]) for a in (0, 1))
    loose = safety.retuned(following_error_m=(0.0, 0.0))
    _not_nominal(path, compiled, _encoder(12, far), 11, loose)
    loose.allow_return(20, q_far)                  # a re-entry from there
    assert path.run(_encoder(12, far), 11, PERIOD_NS, loose) == STEPPED
    assert not loose.check(12, q_far, points[12].position)     # the reference agrees


def test_a_non_finite_reference_and_a_non_finite_result():
    compiled, ref, path, points, safety = _setup()
    on = _counts(compiled, points[20].position)
    compiled.update(on, points[20].position, points[20].velocity, points[20].acceleration)
    ref.update(on, points[20].position, points[20].velocity, points[20].acceleration)
    nan_point = dataclasses.replace(points[22], position=(math.nan, 0.8))
    _period, _total, bad = conversions.decode_reference_chunk(
        conversions.reference_chunk_cdr(22, [nan_point], PERIOD_NS, 10_000, 0, FRAME))
    path.add_reference(bad, 20)                 # the reference of 22: not finite
    _not_nominal(path, compiled, _encoder(21, on), 20, safety)
    compiled.theta[0] = ref.theta[0] = math.inf  # the law's result is not finite
    assert path.run(_encoder(23, on), 22, PERIOD_NS, safety) == NON_FINITE
    out_c = compiled.kernel_output(False)
    out_r = ref.update(on, points[24].position, points[24].velocity, points[24].acceleration)
    assert not out_c.ok and not out_r.ok
    assert out_c.da == out_r.da == (0, 0)


def test_the_build_step_calls_every_node_kernel():
    """tools/bootstrap.sh runs warm_kernels after colcon build: it must run on its own."""
    from xytable_control import warm_kernels
    assert warm_kernels.warm() > 0.0
