"""Using a lockstep run from ROS tools while it goes: the hardware's ~/pause, ~/step and
~/resume services, and a tunable controller parameter set through the parameter services (what
``ros2 service call`` and ``ros2 param set`` call). The baseline is the shared two-cycle run of
the same scenario and seed (conftest.reference_runs)."""
import os
import subprocess
import sys
import time

import numpy as np
import pytest
from helpers.cli import ROOT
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


class _Probe:
    """An rclpy node of the test's own: the services of the run, and the controller's state."""

    def __init__(self, env):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from xytable_common import contract
        from xytable_msgs.msg import ControllerState
        rclpy.init(domain_id=int(env['ROS_DOMAIN_ID']))
        self.node = rclpy.create_node('live_probe')
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.newest = -1
        self.node.create_subscription(ControllerState, contract.CONTROLLER_STATE_TOPIC,
                                      self._on_state, contract.STREAM_QOS)

    def _on_state(self, msg) -> None:
        self.newest = max(self.newest, int(msg.sample))

    def call(self, srv_type, name, request, timeout=60.0):
        client = self.node.create_client(srv_type, name)
        deadline = time.monotonic() + timeout
        while not client.wait_for_service(timeout_sec=0.1):
            self.executor.spin_once(timeout_sec=0.05)
            assert time.monotonic() < deadline, f'no service {name}'
        future = client.call_async(request)
        self.executor.spin_until_future_complete(future, timeout_sec=timeout)
        assert future.done(), f'{name}: no answer within {timeout} s'
        return future.result()

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)

    def wait_state(self, sample: int, timeout=60.0) -> None:
        deadline = time.monotonic() + timeout
        while self.newest < sample:
            self.executor.spin_once(timeout_sec=0.05)
            assert time.monotonic() < deadline, f'controller state {self.newest}, not {sample}'

    def step(self, samples: int):
        from xytable_msgs.srv import Step
        res = self.call(Step, '/xytable_hw_sim/step', Step.Request(samples=samples))
        assert res.success, res.message
        return res

    def trigger(self, name: str):
        from std_srvs.srv import Trigger
        res = self.call(Trigger, f'/xytable_hw_sim/{name}', Trigger.Request())
        assert res.success, res.message
        return res

    def close(self) -> None:
        import rclpy
        self.node.destroy_node()
        rclpy.shutdown()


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
    probe = _Probe(ros_env)
    try:
        _held_at(probe, 0)                      # start_paused: sample 0, then it holds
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
    assert 'watchdog' not in open(os.path.join(bag, 'xytable', 'emulator.log'),
                                  encoding='utf-8').read()
    assert 'no progress' not in out


def test_omega_c_set_during_the_run_changes_the_tracking_from_its_recorded_sample(
        reference_runs, ros_env, tmp_path):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from xytable_analysis.bag_io import load_run
    bag = str(tmp_path / 'retuned')
    proc = _start(ros_env, bag)
    probe = _Probe(ros_env)

    def set_omega(value):
        p = Parameter(name='omega_c_rad_s', value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=value))
        return probe.call(SetParameters, '/xytable_controller/set_parameters',
                          SetParameters.Request(parameters=[p])).results[0]
    try:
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
