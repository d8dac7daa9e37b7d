"""The standard messages beside the contract's (joint_states, table/position,
trajectory/reference_point, trajectory/path), recorded in every run's bag: decimated to the
controller's standard_rate_hz, SI, and the same numbers as the contract's streams."""
from pathlib import Path

import numpy as np
import pytest


def _messages(bag: str, topic: str) -> list:
    from rosbags.highlevel import AnyReader
    with AnyReader([Path(bag)]) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        return [reader.deserialize(raw, c.msgtype) for c, _t, raw in reader.messages(conns)]


def _t(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def test_joint_states_and_points_are_the_controller_state_decimated(reference_runs):
    from xytable_analysis.bag_io import load_run
    from xytable_control.settings import calibration_from_params, default_controller_params
    from xytable_control.standard_topics import decimation
    bag = reference_runs['adaptive']
    run = load_run(bag)
    from xytable_control.schemas import controller_schema
    rate = next(p.default for p in controller_schema() if p.name == 'standard_rate_hz')
    every = decimation(1.0 / run.sample_period_s, rate)
    assert every == 4                                       # 200 Hz -> 50 Hz
    period_ns = int(round(run.sample_period_s * 1e9))
    joints = _messages(bag, '/joint_states')
    samples = [_t(m.header.stamp) // period_ns for m in joints]
    assert samples == list(range(0, int(run.state_sample[-1]) + 1, every))   # every 4th, all
    assert all(list(m.name) == ['x', 'y'] for m in joints)
    cal = calibration_from_params(default_controller_params())
    idx = np.searchsorted(run.encoder_sample, samples)
    measured = np.array([[c.encoder_offset_m + c.encoder_scale_m_per_count * n
                          for c, n in zip(cal, counts)] for counts in run.encoder_counts[idx]])
    np.testing.assert_allclose([m.position for m in joints], measured, rtol=0, atol=1e-12)
    da = run.da_command[np.searchsorted(run.state_sample, samples)]
    np.testing.assert_allclose([m.effort for m in joints],
                               da / [c.da_gain_counts_per_n for c in cal], rtol=1e-12)
    assert all(np.isfinite(m.velocity).all() for m in joints)
    positions = _messages(bag, '/table/position')
    np.testing.assert_allclose([(p.point.x, p.point.y) for p in positions], measured, atol=1e-12)
    refs = _messages(bag, '/trajectory/reference_point')
    assert len(refs) == len(joints)
    ref = dict(zip(run.ref_sample.tolist(), run.ref_position.tolist()))
    np.testing.assert_allclose([(p.point.x, p.point.y) for p in refs],
                               [ref[k] for k in samples], atol=1e-12)
    assert {p.header.frame_id for p in positions + refs} == {'xytable'}


def test_the_reference_path_is_recorded_once(reference_runs):
    from xytable_analysis.bag_io import load_run
    bag = reference_runs['adaptive']
    run = load_run(bag)
    paths = _messages(bag, '/trajectory/path')
    assert len(paths) == 1
    poses = paths[0].poses
    assert 100 < len(poses) <= 2000
    ref = dict(zip(run.ref_sample.tolist(), run.ref_position.tolist()))
    period_ns = int(round(run.sample_period_s * 1e9))
    for pose in poses:
        k = _t(pose.header.stamp) // period_ns
        assert (pose.pose.position.x, pose.pose.position.y) == pytest.approx(ref[k], abs=1e-12)


def test_the_standard_topics_add_a_fraction_of_the_bag(reference_runs):
    """Decimated: a few per cent of the per-sample streams' messages."""
    from xytable_analysis.bag_io import load_run
    run = load_run(reference_runs['adaptive'])
    standard = sum(run.topics[t] for t in ('/joint_states', '/table/position',
                                           '/trajectory/reference_point'))
    per_sample = sum(run.topics[t] for t in ('/table/encoder', '/table/setpoint',
                                             '/controller/state', '/table/truth', '/clock'))
    assert 0.1 < standard / per_sample < 0.2      # 3 topics at a quarter of 5
