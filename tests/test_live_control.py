"""Using a lockstep run from ROS tools while it goes: the hardware's ~/pause, ~/step and
~/resume services, and a tunable controller parameter set through the parameter services (what
``ros2 service call`` and ``ros2 param set`` call). The baseline is the shared two-cycle run of
the same scenario and seed (conftest.reference_runs)."""
import os
import subprocess
import sys

import numpy as np
import pytest
from helpers.cli import ROOT
from helpers.probe import Probe
from helpers.runs import assert_same_streams

RUN = ['run', '--scenario', 'full-unknown-adaptive', '--cycles', '2', '--seed', '5']
HELD_S = 1.5      # a pause longer than the controller's hardware_timeout_s (1 s)


def _setpoints(bag: str) -> dict[int, tuple[int, int]]:
    """sample -> (x_da, y_da) of every setpoint in a bag (a repeat is the same message)."""
    from rosbags.highlevel import AnyReader
    from pathlib import Path
    out = {}
    with AnyReader([Path(bag)]) as reader:
        conns = [c for c in reader.connections if c.topic == '/table/setpoint']
        for conn, _t, raw in reader.messages(connections=conns):
            m = reader.deserialize(raw, conn.msgtype)
            assert out.setdefault(m.sample, (m.x_da, m.y_da)) == (m.x_da, m.y_da)
    return out


def _start(env, bag):
    return subprocess.Popen([sys.executable, '-m', 'xytable_bringup.cli', *RUN, '--bag', bag,
                             '--set', 'xytable_hw_sim.start_paused=true'], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _finish(proc) -> str:
    out = proc.communicate(timeout=300)[0]
    assert proc.returncode == 0, out
    return out


def _held_at(probe, sample: int) -> None:
    """The run holds: the controller answered ``sample`` and nothing comes after it."""
    probe.wait_state(sample)
    probe.spin_for(HELD_S)
    assert probe.newest == sample


def test_a_paused_stepped_and_resumed_run_is_the_run_never_paused(reference_runs, ros_env,
                                                                  tmp_path):
    from xytable_analysis.bag_io import load_run
    bag = str(tmp_path / 'paused')
    proc = _start(ros_env, bag)
    probe = Probe(ros_env)
    try:
        probe.wait_matched()
        probe.spin_for(HELD_S)                  # start_paused: held at sample 0
        assert probe.newest <= 0
        assert probe.step(300).sample == 300
        _held_at(probe, 300)                    # exactly 300 more, then it holds again
        probe.trigger('resume')
        probe.wait_state(500)
        paused = probe.trigger('pause').message  # mid-run, wherever it is
        k = int(paused.rsplit(' ', 1)[1])
        _held_at(probe, k)
        probe.trigger('resume')
    finally:
        probe.close()
    out = _finish(proc)
    base, run = load_run(reference_runs['adaptive']), load_run(bag)
    assert_same_streams(base, run)
    assert _setpoints(reference_runs['adaptive']) == _setpoints(bag)
    # nothing timed out: no watchdog, no lost hardware, no stall
    log = open(os.path.join(bag, 'xytable', 'controller.log'), encoding='utf-8').read()
    assert 'hardware gone' not in log and 'paused' in log
    assert 'watchdog' not in open(os.path.join(bag, 'xytable', 'hardware.log'),
                                  encoding='utf-8').read()
    assert 'no progress' not in out


def test_omega_c_set_during_the_run_changes_the_tracking_from_its_recorded_sample(
        reference_runs, ros_env, tmp_path):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from xytable_analysis.bag_io import load_run
    bag = str(tmp_path / 'retuned')
    proc = _start(ros_env, bag)
    probe = Probe(ros_env)

    def set_omega(value):
        p = Parameter(name='omega_c_rad_s', value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=value))
        return probe.call(SetParameters, '/xytable_controller/set_parameters',
                          SetParameters.Request(parameters=[p])).results[0]
    try:
        probe.wait_matched()
        probe.step(300)
        probe.wait_state(300)
        refused = set_omega(-5.0)               # the schema's own check, ROS's answer
        assert not refused.successful and 'out of range' in refused.reason, refused.reason
        answer = set_omega(60.0)
        assert answer.successful, answer.reason
        probe.trigger('resume')
    finally:
        probe.close()
    _finish(proc)
    base, run = load_run(reference_runs['adaptive']), load_run(bag)
    assert [(c['sample'], c['name'], c['value'], c['node']) for c in run.parameter_changes] == \
        [(301, 'omega_c_rad_s', '60.0', '/xytable_controller')]
    s = run.parameter_changes[0]['sample']
    a, b = _setpoints(reference_runs['adaptive']), _setpoints(bag)
    assert all(a[j] == b[j] for j in range(1, s + 1))       # computed before the change
    assert a[s + 1] != b[s + 1]                            # the first with the new gain
    # setpoint s + 1 drives [t_(s+1), t_(s+2)): the encoder from sample s + 2 on
    np.testing.assert_array_equal(base.encoder_counts[:s + 2], run.encoder_counts[:s + 2])
    assert not np.array_equal(base.encoder_counts[s + 2:], run.encoder_counts[s + 2:])
    # the analysis shows it: the change in its table, and a different tracking
    from xytable_analysis.report import analyze
    text = analyze([bag])
    assert run.parameter_changes[0]['previous'] == '25.132741228718345'   # controller.yaml
    assert 'parameters set during the run' in text
    assert 'omega_c_rad_s: 25.132741228718345 -> 60.0' in text
    from xytable_analysis.metrics import summary
    c2 = [next(r for r in summary(x)['cycles'] if r['cycle'] == 2) for x in (base, run)]
    assert c2[0]['y_max_mm'] != pytest.approx(c2[1]['y_max_mm'], rel=1e-3)
