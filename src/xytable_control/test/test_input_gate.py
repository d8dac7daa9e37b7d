"""The controller's input gate (pure policy) and the core's bridging of missing samples."""
import math

import pytest

from xytable_control.controller import XYTableController
from xytable_contract.codes import ENCODER_FAULT
from xytable_control.input_gate import EncoderInput, InputGate
from xytable_control.settings import controller_config_from_params, default_controller_params

P = 5_000_000


def _gate(**kw):
    return InputGate(P, **kw)


def _feed(gate, samples, have_reference=True):
    return [gate.decide(EncoderInput(k, period_ns=P), have_reference) for k in samples]


def test_in_order_samples_step_and_adapt():
    d = _feed(_gate(), range(5))
    assert all(x.action == 'step' and x.bridged == 0 and x.adapt for x in d)


def test_a_lost_encoder_message_is_bridged_not_zeroed():
    gate = _gate()
    d = _feed(gate, [0, 1, 2, 4, 5])
    assert d[3].action == 'step' and d[3].bridged == 1 and not d[3].adapt
    assert d[4].action == 'step' and d[4].adapt
    assert gate.counts['bridged'] == 1 and gate.counts['gaps'] == 1 and gate.counts['held'] == 0


def test_a_burst_of_stale_samples_only_the_newest_is_acted_on():
    gate = _gate()
    _feed(gate, [0, 1, 2])
    for k in range(3, 7):                       # four samples arrive before the node runs
        gate.push(EncoderInput(k, period_ns=P))
    superseded, newest = gate.take()
    assert newest.sample == 6 and [s.sample for s in superseded] == [3, 4, 5]
    assert gate.take() == ([], None)
    assert gate.counts['stale'] == 3
    # the superseded ones arrived: their measurements are taken, nothing is bridged
    assert [gate.observe(s).action for s in superseded] == ['observe'] * 3
    d = gate.decide(newest, True)
    assert d.action == 'step' and d.bridged == 0 and d.adapt
    assert gate.counts['bridged'] == 0 and gate.counts['held'] == 0


def test_a_burst_longer_than_max_bridged_samples_after_a_stall_is_not_a_long_gap():
    gate = _gate(max_bridged_samples=3)
    _feed(gate, [0, 1, 2])
    for k in (3, 4, 6, 7, 8, 9, 10, 12):        # a 10-sample burst; 5 and 11 were lost
        gate.push(EncoderInput(k, period_ns=P))
    superseded, newest = gate.take()
    obs = [gate.observe(s) for s in superseded]
    assert [o.bridged for o in obs] == [0, 0, 1, 0, 0, 0, 0]     # 5 bridged
    d = gate.decide(newest, True)
    assert d.action == 'step' and d.bridged == 1 and not d.adapt   # 11 bridged
    assert gate.counts['bridged'] == 2 and gate.counts['long_gaps'] == 0


def test_a_superseded_sample_after_a_long_gap_or_a_fault_is_not_observed():
    gate = _gate(max_bridged_samples=3)
    _feed(gate, [0, 1])
    assert gate.observe(EncoderInput(6, period_ns=P)) is None          # 4 missing before it
    assert gate.observe(EncoderInput(2, status=1, period_ns=P)) is None   # a fault
    assert gate.observe(EncoderInput(1, period_ns=P)) is None          # not newer
    d = gate.decide(EncoderInput(7, period_ns=P), True)
    assert d.action == 'hold' and gate.counts['long_gaps'] == 1        # the gap decides


def test_an_older_sample_does_not_replace_a_newer_one_waiting():
    gate = _gate()
    gate.push(EncoderInput(9, period_ns=P))
    gate.push(EncoderInput(8, period_ns=P))
    assert gate.take()[1].sample == 9 and gate.counts['stale'] == 1


def test_a_gap_longer_than_max_bridged_samples_holds_zero_and_is_counted():
    gate = _gate(max_bridged_samples=3)
    d = _feed(gate, [0, 1, 2, 3, 8, 9])
    assert d[4].action == 'hold' and d[4].bridged == 4 and 'max_bridged_samples' in d[4].reason
    assert d[5].action == 'step'
    assert gate.counts['long_gaps'] == 1 and gate.counts['held'] == 1
    assert _feed(_gate(max_bridged_samples=3), [0, 4])[1].action == 'step'   # 3 missing: bridged


def test_faults_resends_and_out_of_order():
    gate = _gate()
    assert gate.decide(EncoderInput(0, period_ns=P), True).action == 'step'
    assert gate.decide(EncoderInput(0, period_ns=P), True).action == 'resend'
    assert gate.decide(EncoderInput(1, ENCODER_FAULT, P), True).action == 'hold'
    assert gate.decide(EncoderInput(2, period_ns=P), False).reason == 'no reference for sample 3'
    assert 'controller configured' in gate.decide(EncoderInput(3, period_ns=2 * P), True).reason
    assert gate.decide(EncoderInput(1, period_ns=P), True).action == 'ignore'
    c = gate.counts
    assert (c['resends'], c['hardware_fault'], c['missing_reference'], c['period_mismatch'],
            c['backwards'], c['held']) == (1, 1, 1, 1, 1, 3)


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match='max_bridged_samples'):
        InputGate(P, max_bridged_samples=-1)


def _controller():
    p = default_controller_params()
    p.update(mode='fixed', initial_fraction=1.0)
    return XYTableController(controller_config_from_params(p), (0.8, 0.8))


def _counts(ctrl, x, y):
    cal = ctrl.cfg.calibration
    return (round((x - cal[0].encoder_offset_m) / cal[0].encoder_scale_m_per_count),
            round((y - cal[1].encoder_offset_m) / cal[1].encoder_scale_m_per_count))


def test_bridging_keeps_the_prediction_in_step_with_a_moving_table():
    """A table moving at 0.3 m/s: after a lost sample the bridged prediction is as good as the
    uninterrupted one; without the bridge it would be a whole sample (1.5 mm) behind."""
    v, dt = 0.3, 0.005
    full, gap = _controller(), _controller()
    for ctrl in (full, gap):
        ctrl.update(_counts(ctrl, 0.8, 0.8), (0.8, 0.8), (0.0, 0.0), (0.0, 0.0))
    for k in range(1, 200):
        pos = 0.8 + v * dt * k
        ref = (pos + v * dt, pos + v * dt), (v, v), (0.0, 0.0)
        out_full = full.update(_counts(full, pos, pos), *ref)
        if k == 150:
            gap.bridge(0)      # no-op
            continue           # sample 150 never arrives
        if k == 151:
            gap.bridge(1)
        out_gap = gap.update(_counts(gap, pos, pos), *ref, adapt=k != 151)
        if k == 151:          # the first sample after the gap
            assert out_gap.position_estimate_m[0] == pytest.approx(
                out_full.position_estimate_m[0], abs=2e-5)
            assert out_gap.velocity_estimate_mps[1] == pytest.approx(
                out_full.velocity_estimate_mps[1], rel=0.02)


def test_hold_with_counts_measures_and_commands_zero():
    ctrl = _controller()
    ctrl.update(_counts(ctrl, 0.8, 0.8), (0.8, 0.8), (0.0, 0.0), (0.0, 0.0))
    out = ctrl.hold(_counts(ctrl, 0.801, 0.8))
    assert out.da == (0, 0) and out.position_measured_m[0] == pytest.approx(0.801, abs=1e-5)
    assert all(math.isnan(v) for v in out.s_mps)
    assert ctrl.hold() is None


def test_burst_gives_the_newest_and_the_observations_with_their_messages():
    gate = _gate()
    _feed(gate, [0, 1])
    newest, observed = gate.burst([EncoderInput(k, period_ns=P, payload=f'm{k}')
                                   for k in (2, 4, 5)])
    assert newest.sample == 5 and newest.payload == 'm5'
    assert [(d.sample, d.bridged, d.payload) for d in observed] == [(2, 0, 'm2'), (4, 1, 'm4')]
    assert gate.decide(newest, True).bridged == 0 and gate.counts['stale'] == 2


def test_arrival_timing_keeps_the_longest_gap_and_the_longest_wait_with_their_samples():
    from xytable_control.input_gate import ArrivalTiming
    t = ArrivalTiming()
    for k, (taken, delay) in enumerate([(0.000, 1e-4), (0.005, 2e-4), (0.010, None),
                                        (0.062, 1e-4), (0.063, 3e-3), (0.067, 2e-4)]):
        t.note(k, taken, delay)
    v = t.values()
    assert (v['sample_gap_max_us'], v['sample_gap_max_at']) == ('52000', 3)
    assert (v['take_delay_max_us'], v['take_delay_max_at']) == ('3000', 4)


def test_handling_times_percentiles_are_exact_to_the_microsecond():
    from xytable_control.handling import COARSE_US, FINE_US, HandlingTimes, MAX_US
    h = HandlingTimes()
    assert h.values()['handling_p50_us'] == -1
    for us in [10] * 49 + [20] * 50 + [900]:
        h.note(us * 1000 + 999)           # truncated to the microsecond
    v = h.values()
    assert (v['handling_p50_us'], v['handling_p99_us'], v['handling_max_us'],
            v['handling_count']) == (20, 20, 900, 100)
    assert set(HandlingTimes('update').values()) == {'update_p50_us', 'update_p99_us',
                                                     'update_max_us', 'update_count'}
    assert h.percentiles_us(100.0) == [900]
    h.note((FINE_US + 3 * COARSE_US + 7) * 1000)      # a coarse bin: its lower edge
    assert h.percentiles_us(100.0) == [FINE_US + 3 * COARSE_US]
    h.note((MAX_US + 5) * 1000)                        # beyond the last bin: in it
    assert h.max_us == MAX_US + 5 and h.percentiles_us(100.0) == [MAX_US]
