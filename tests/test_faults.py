"""Faults and bad input, injected through real processes; each test asserts the safe outcome."""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from helpers.cli import ROOT, xytable
from helpers.runs import encoder_samples_written


def _start_run(args, env):
    return subprocess.Popen([sys.executable, '-m', 'xytable_bringup.cli', 'run', *args], cwd=ROOT,
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


HOLD_AT = 170          # the emulator holds its sample clock there: the kill lands at that sample
HOLD = ['--set', f'hw_sim.pause_at_sample={HOLD_AT}']


def _kill_child(run: subprocess.Popen, exe: str, bag: str, timeout=60):
    """SIGKILL the run's node process `exe` while the emulator holds at sample HOLD_AT (the
    run was started with HOLD): once the recorder has written samples 0..HOLD_AT. Never a
    race against the run's end, however fast the host."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and run.poll() is None:
        if encoder_samples_written(bag) >= HOLD_AT + 1:
            children = subprocess.run(['pgrep', '-P', str(run.pid)], capture_output=True,
                                      text=True).stdout.split()
            for pid in children:
                with open(f'/proc/{pid}/cmdline', 'rb') as fh:
                    if exe.encode() in fh.read():
                        os.kill(int(pid), signal.SIGKILL)
                        return True
        time.sleep(0.05)
    return False


def test_controller_killed_emulator_zeroes_current_and_latches(ros_env, tmp_path):
    from xytable_analysis.bag_io import load_run
    from helpers.probe import Probe
    bag = str(tmp_path / 'ctl_killed')
    run = _start_run(['--cycles', '3', '--bag', bag, *HOLD], ros_env)
    probe = Probe(ros_env)
    try:
        assert probe.lifecycle_state() == 'active'   # the hardware found before the kill
        assert _kill_child(run, 'controller_node', bag)
        probe.trigger('resume')         # the clock goes on: the controller's silence counts
    finally:
        probe.close()
    out, _ = run.communicate(timeout=60)
    assert run.returncode == 3, out
    assert 'controller node died (killed by SIGKILL)' in out
    data = load_run(bag)                       # the recorder kept going and closed the bag
    hw = data.diagnostics['xytable_hw_sim: amplifiers']
    assert hw['fault'] == 'True' and hw['faults'] == '1' and 'controller silent' in hw['fault_reason'], out
    faulted = data.encoder_sample[data.encoder_status == 1]
    assert len(faulted) > 50, 'the coast-down after the fault was recorded'
    from rosbags.highlevel import AnyReader
    from pathlib import Path
    with AnyReader([Path(bag)]) as reader:
        conns = [c for c in reader.connections if c.topic == '/table/truth']
        applied = {reader.deserialize(raw, c.msgtype).sample: tuple(reader.deserialize(raw, c.msgtype).da_applied)
                   for c, _, raw in reader.messages(connections=conns)}
    first_fault = int(faulted.min())
    assert first_fault > HOLD_AT                 # tripped after the held sample, not before
    assert all(applied[k] == (0, 0) for k in applied if k > first_fault + 1)


def test_emulator_killed_run_fails_clearly_and_nothing_hangs(ros_env, tmp_path):
    from xytable_analysis.bag_io import load_run
    bag = str(tmp_path / 'emu_killed')
    t0 = time.monotonic()
    run = _start_run(['--cycles', '3', '--bag', bag, *HOLD], ros_env)
    assert _kill_child(run, 'sim_node', bag)
    out, _ = run.communicate(timeout=60)
    assert time.monotonic() - t0 < 60
    assert run.returncode == 3, out
    assert 'hardware stopped (killed by SIGKILL)' in out
    assert 'hardware silent' in out
    data = load_run(bag)
    assert data.diagnostics['xytable_controller']['_message'].startswith('hardware silent')
    left = subprocess.run(['pgrep', '-P', str(run.pid)], capture_output=True, text=True).stdout
    assert left.strip() == ''


@pytest.mark.parametrize('args,needle', [
    (['--set', 'hw_sim.plant.x.mass_kg=-1'], 'mass_kg'),
    (['--sample-rate', '0'], 'allowed 100 .. 2000 Hz'),
    (['--scenario', 'nope'], 'unknown scenario'),
    (['--set', 'controller.no_such_gain=3'], 'unknown parameter(s) no_such_gain'),
    (['--set', 'controller.beta_c=-2'], 'beta_c'),
    (['--set', 'controller.initial_parameters_file=/nonexistent/theta.yaml'], 'does not exist'),
    (['--set', 'trajectory.radius_m=0.9'], 'radius_m'),
    (['--set', 'badkey'], 'expected node.param=value'),
])
def test_bad_configuration_is_refused_before_anything_moves(ros_env, tmp_path, args, needle):
    bag = str(tmp_path / 'never')
    proc = xytable(['run', '--bag', bag, *args], ros_env, timeout=60)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert needle in proc.stderr
    assert not os.path.exists(bag)


def test_malformed_yaml_file_is_refused(ros_env, tmp_path):
    bad = tmp_path / 'theta.yaml'
    bad.write_text('parameters: [1, 2\n  nope: ]\n')
    proc = xytable(['run', '--bag', str(tmp_path / 'b'), '--set',
                    f'controller.initial_parameters_file={bad}'], ros_env, timeout=60)
    assert proc.returncode == 2 and 'not valid YAML' in proc.stderr


def test_node_refuses_out_of_range_parameter_at_start(ros_env):
    from xytable_bringup.graph.nodes import executable
    proc = subprocess.run([executable('xytable_hw_sim', 'sim_node'), '--ros-args', '-p',
                           'sample_rate_hz:=5000.0'], env=ros_env, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 2
    assert "'sample_rate_hz'" in proc.stderr and '100.0, 2000.0' in proc.stderr


def test_bad_setpoints_are_rejected_counted_and_never_applied(ros_env):
    """A scripted controller sends duplicates, stale, far-future and out-of-range setpoints."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from xytable_common.qos import DIAGNOSTICS_QOS, REFERENCE_QOS, STREAM_QOS
    from xytable_contract.topics import (CONTROLLER_STATE_TOPIC, ENCODER_TOPIC, REFERENCE_TOPIC,
                                         SETPOINT_TOPIC, TRUTH_TOPIC)
    from xytable_msgs.msg import AmplifierSetpoint, EncoderSample, PlantTruth
    from xytable_bringup.graph.nodes import executable
    emu = subprocess.Popen([executable('xytable_hw_sim', 'sim_node'), '--ros-args', '-p',
                            'max_samples:=80', '-p', 'required_subscribers:=1',
                            '-p', 'diagnostics_period_s:=0.2'], env=ros_env,
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    rclpy.init(domain_id=int(ros_env['ROS_DOMAIN_ID']))
    try:
        node = rclpy.create_node('bad_controller')
        pub = node.create_publisher(AmplifierSetpoint, SETPOINT_TOPIC, STREAM_QOS)
        applied, diag = [], {}

        def sp(sample, x, y):
            pub.publish(AmplifierSetpoint(sample=sample, x_da=x, y_da=y))

        def on_enc(msg):
            k = msg.sample
            if k % 4 == 1:
                sp(k + 1, 100, 100)
                sp(k + 1, 999, 999)            # duplicate: rejected
            elif k % 4 == 2:
                sp(k, 999, 999)                # stale: its instant has passed
                sp(k + 1, 100, 100)
            elif k % 4 == 3:
                sp(k + 40, 999, 999)           # wrong sample (far ahead)
                sp(k + 1, 40000, -40000)       # outside the converter word
                sp(k + 1, 100, 100)
            else:
                sp(k + 1, 100, 100)
        node.create_subscription(EncoderSample, ENCODER_TOPIC, on_enc, STREAM_QOS)
        node.create_subscription(PlantTruth, TRUTH_TOPIC,
                                 lambda m: applied.append(tuple(m.da_applied)), STREAM_QOS)
        node.create_subscription(DiagnosticArray, '/diagnostics', lambda m: diag.update(
            {s.name: {kv.key: kv.value for kv in s.values} for s in m.status}), DIAGNOSTICS_QOS)
        end = time.monotonic() + 40
        while emu.poll() is None and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        for _ in range(10):
            rclpy.spin_once(node, timeout_sec=0.05)
        node.destroy_node()
    finally:
        rclpy.shutdown()
        if emu.poll() is None:
            emu.kill()
    out = emu.communicate(timeout=20)[0]
    assert emu.returncode == 0, out
    hw = diag['xytable_hw_sim: amplifiers']
    assert int(hw['rejected_stale']) >= 30 and int(hw['rejected_wrong_sample']) >= 15
    assert int(hw['rejected_range']) >= 15 and hw['fault'] == 'False'
    assert set(applied) <= {(0, 0), (100, 100)} and (100, 100) in applied


def test_controller_holds_safe_output_on_jumps_and_missing_or_nan_reference(ros_env):
    import math
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from xytable_common.qos import DIAGNOSTICS_QOS, REFERENCE_QOS, STREAM_QOS
    from xytable_contract.topics import (CONTROLLER_STATE_TOPIC, ENCODER_TOPIC, REFERENCE_TOPIC,
                                         SETPOINT_TOPIC, TRUTH_TOPIC)
    from xytable_control.trajectory import reference_at, TrajectoryParams
    from xytable_control import conversions
    from xytable_msgs.msg import AmplifierSetpoint, ControllerState, EncoderSample, ReferenceChunk
    from xytable_bringup.graph.nodes import executable
    ctl = subprocess.Popen([executable('xytable_control', 'controller_node')], env=ros_env,
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    rclpy.init(domain_id=int(ros_env['ROS_DOMAIN_ID']))
    setpoints, diag, states = {}, {}, {}
    try:
        node = rclpy.create_node('scripted_hardware')
        enc_pub = node.create_publisher(EncoderSample, ENCODER_TOPIC, STREAM_QOS)
        ref_pub = node.create_publisher(ReferenceChunk, REFERENCE_TOPIC, REFERENCE_QOS)
        node.create_subscription(AmplifierSetpoint, SETPOINT_TOPIC,
                                 lambda m: setpoints.__setitem__(m.sample, (m.x_da, m.y_da)),
                                 STREAM_QOS)
        node.create_subscription(ControllerState, CONTROLLER_STATE_TOPIC,
                                 lambda m: states.__setitem__(m.sample, m.status),
                                 STREAM_QOS)
        node.create_subscription(DiagnosticArray, '/diagnostics', lambda m: diag.update(
            {s.name: {kv.key: kv.value for kv in s.values} for s in m.status}), DIAGNOSTICS_QOS)
        end = time.monotonic() + 20
        while ref_pub.get_subscription_count() == 0 and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        p = TrajectoryParams()
        pts = [reference_at(p, k * 0.005) for k in range(60)]
        chunk = conversions.reference_chunk(0, pts, 5_000_000, 10_000, 0)
        chunk.samples = [s for s in chunk.samples if s.sample != 31]       # a missing sample
        chunk.samples[40].position[0] = math.nan                           # sample 41: NaN
        ref_pub.publish(chunk)
        end = time.monotonic() + 20          # the controller joins once the reference is in
        while enc_pub.get_subscription_count() == 0 and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        time.sleep(0.5)
        x0, y0 = pts[0].position
        cx = round((x0 - 0.28) / 3.5316e-06)
        cy = round((y0 - 1.17) / 1.62999e-05)
        # a long jump (5 missing), a short gap (2 missing: bridged) and a step back
        script = list(range(0, 20)) + [25] + list(range(26, 35)) + list(range(37, 50)) + [10]
        for k in script:
            msg = EncoderSample(sample=k, sample_period_ns=5_000_000, x_counts=cx, y_counts=cy)
            msg.header.stamp.nanosec = k * 5_000_000
            enc_pub.publish(msg)
            t_end = time.monotonic() + 0.02
            while time.monotonic() < t_end:
                rclpy.spin_once(node, timeout_sec=0.005)
        end = time.monotonic() + 3
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        node.destroy_node()
    finally:
        rclpy.shutdown()
        ctl.send_signal(signal.SIGINT)
        out = ctl.communicate(timeout=20)[0]
    c = diag['xytable_controller']
    assert int(c['gaps']) == 2 and int(c['long_gaps']) == 1 and int(c['bridged']) == 7
    assert int(c['backwards']) == 1
    assert int(c['missing_reference']) >= 1 and int(c['bad_reference']) == 1
    assert int(c['held']) >= 3, c
    assert setpoints[26] == (0, 0)        # the jump 19 -> 25 (> max_bridged_samples) is held
    assert states[25] == ControllerState.STATUS_HOLD
    assert states[37] == ControllerState.STATUS_OK   # the gap 34 -> 37 is bridged, not zeroed
    assert setpoints[31] == (0, 0)        # no reference for sample 31 (computed at 30)
    assert setpoints[41] == (0, 0)        # NaN reference for sample 41


def test_realtime_with_injected_latency_jitter_and_drops_is_counted(reference_runs, ros_env,
                                                                    tmp_path):
    """Setpoints delayed 4 +- 3 ms and 5 % dropped at 200 Hz (a 5 ms period): counted late and
    missing. Either the loop still tracks better than PD does without any of it (cycle 1,
    lockstep, the same seed), or it tripped (on the following-error limit, or the amplifier
    watchdog when the delays, plus a loaded host, leave it 50 ms without a setpoint); and
    while it was under control the true error never went beyond the 30 mm limit by more than
    one sample's travel at the circle's top speed (before the limit existed, one such run
    left the 200 mm circle by 237 mm)."""
    from xytable_analysis.bag_io import load_run
    from xytable_analysis.metrics import fault_mask, truth_error
    bag = str(tmp_path / 'inj')
    proc = xytable(['run', '--mode', 'realtime', '--cycles', '1', '--seed', '5', '--bag', bag,
                    '--inject', 'delay=0.004,jitter=0.003,drop=0.05'], ros_env, timeout=120)
    tripped = proc.returncode == 3 and 'tripped during the run' in proc.stderr
    assert proc.returncode == 0 or tripped, proc.stdout + proc.stderr
    js = json.loads(xytable(['analyze', bag, '--json'], ros_env, check=True).stdout)
    assert int(js['hardware']['late']) > 50 and int(js['hardware']['missing']) > 20
    pd = json.loads(xytable(['analyze', reference_runs['pd'], '--json'], ros_env,
                            check=True).stdout)
    pd_cycle1 = next(r for r in pd['cycles_truth'] if r['cycle'] == 1)
    evaluated = [r for r in js['cycles_truth'] if not r.get('faulted')]
    assert tripped or evaluated
    for r in evaluated:
        assert r['y_max_mm'] < pd_cycle1['y_max_mm'] and r['x_max_mm'] < pd_cycle1['x_max_mm'], \
            (r, pd_cycle1)
    run = load_run(bag)
    sample, _phase, _cycle, err = truth_error(run)
    controlled = ~fault_mask(run, sample)
    if np.any(~controlled):
        controlled &= sample < sample[~controlled].min()
    top_speed_mps = 0.2 * 4 * np.pi / 3.5                       # R_d omega_d, eq. (8)
    limit_mm = 30.0 + top_speed_mps * run.sample_period_s * 1e3
    assert np.max(np.abs(err[controlled])) * 1e3 <= limit_mm


def test_lockstep_controller_waits_for_a_late_reference_through_repeats(ros_env):
    """The controller joins the sample loop (subscribes to the encoder) only once the first
    reference chunk is in; a sample whose next reference is late (the second chunk) and its
    repeats, as the emulator's handshake sends them, wait for it instead of holding, so
    lockstep stays deterministic."""
    import rclpy
    from xytable_common.qos import DIAGNOSTICS_QOS, REFERENCE_QOS, STREAM_QOS
    from xytable_contract.topics import (CONTROLLER_STATE_TOPIC, ENCODER_TOPIC, REFERENCE_TOPIC,
                                         SETPOINT_TOPIC, TRUTH_TOPIC)
    from xytable_control.trajectory import reference_at, TrajectoryParams
    from xytable_control import conversions
    from xytable_msgs.msg import AmplifierSetpoint, EncoderSample, ReferenceChunk
    from diagnostic_msgs.msg import DiagnosticArray
    from xytable_bringup.graph.nodes import executable
    ctl = subprocess.Popen([executable('xytable_control', 'controller_node'), '--ros-args', '-p',
                            'reference_wait_s:=10.0'], env=ros_env, stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True)
    rclpy.init(domain_id=int(ros_env['ROS_DOMAIN_ID']))
    setpoints, diag = [], {}
    try:
        node = rclpy.create_node('late_reference')
        enc_pub = node.create_publisher(EncoderSample, ENCODER_TOPIC, STREAM_QOS)
        ref_pub = node.create_publisher(ReferenceChunk, REFERENCE_TOPIC, REFERENCE_QOS)
        node.create_subscription(AmplifierSetpoint, SETPOINT_TOPIC,
                                 lambda m: setpoints.append((m.sample, m.x_da, m.y_da)), STREAM_QOS)
        node.create_subscription(DiagnosticArray, '/diagnostics', lambda m: diag.update(
            {s.name: {kv.key: kv.value for kv in s.values} for s in m.status}), DIAGNOSTICS_QOS)

        def spin(seconds, until=lambda: False):
            end = time.monotonic() + seconds
            while time.monotonic() < end and not until():
                rclpy.spin_once(node, timeout_sec=0.02)
        spin(20, lambda: ref_pub.get_subscription_count() > 0)
        spin(1.0)
        assert enc_pub.get_subscription_count() == 0, 'subscribed to the encoder without a reference'
        p = TrajectoryParams()
        pts = [reference_at(p, k * 0.005) for k in range(200)]
        ref_pub.publish(conversions.reference_chunk(0, pts[:10], 5_000_000, 10_000, 0))
        spin(20, lambda: enc_pub.get_subscription_count() > 0)
        spin(0.5)
        x0, y0 = pts[0].position

        def sample(k):
            msg = EncoderSample(sample=k, sample_period_ns=5_000_000,
                                x_counts=round((x0 - 0.28) / 3.5316e-06) + 300,   # off the reference
                                y_counts=round((y0 - 1.17) / 1.62999e-05) - 100)
            msg.header.stamp.nanosec = k * 5_000_000
            enc_pub.publish(msg)
        for k in range(9):                     # samples 0..8: the first chunk covers k + 1
            sample(k)
            spin(5, lambda: len(setpoints) > k)
        assert [s[0] for s in setpoints] == list(range(1, 10))
        for _ in range(3):                     # sample 9 and two handshake repeats
            sample(9)
            spin(0.2)
        assert len(setpoints) == 9, 'no answer may be given before the reference is there'
        ref_pub.publish(conversions.reference_chunk(10, pts[10:], 5_000_000, 10_000,
                                                    10 * 5_000_000))
        spin(1.5)
        node.destroy_node()
    finally:
        rclpy.shutdown()
        ctl.send_signal(signal.SIGINT)
        ctl.communicate(timeout=20)
    assert len(setpoints) == 10 and setpoints[9][0] == 10
    assert setpoints[9][1:] != (0, 0)          # computed, not the held safe output
    c = diag['xytable_controller']
    assert c['held'] == '0' and int(c['resends']) >= 1


def test_controller_does_not_join_the_loop_on_a_reference_for_another_period(ros_env):
    """A reference generated for 1 kHz reaches a 200 Hz controller: it never subscribes to
    the encoder (so the hardware does not start on it) and says why, naming the parameter."""
    import rclpy
    from xytable_common.qos import DIAGNOSTICS_QOS, REFERENCE_QOS, STREAM_QOS
    from xytable_contract.topics import (CONTROLLER_STATE_TOPIC, ENCODER_TOPIC, REFERENCE_TOPIC,
                                         SETPOINT_TOPIC, TRUTH_TOPIC)
    from xytable_control.trajectory import reference_at, TrajectoryParams
    from xytable_control import conversions
    from xytable_msgs.msg import EncoderSample, ReferenceChunk
    from xytable_bringup.graph.nodes import executable
    ctl = subprocess.Popen([executable('xytable_control', 'controller_node')], env=ros_env,
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    rclpy.init(domain_id=int(ros_env['ROS_DOMAIN_ID']))
    try:
        node = rclpy.create_node('wrong_period_reference')
        enc_pub = node.create_publisher(EncoderSample, ENCODER_TOPIC, STREAM_QOS)
        ref_pub = node.create_publisher(ReferenceChunk, REFERENCE_TOPIC, REFERENCE_QOS)
        end = time.monotonic() + 20
        while ref_pub.get_subscription_count() == 0 and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        pts = [reference_at(TrajectoryParams(), k * 0.001) for k in range(100)]
        ref_pub.publish(conversions.reference_chunk(0, pts, 1_000_000, 10_000, 0))
        end = time.monotonic() + 6.5            # past the controller's first warning (5 s)
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
            assert enc_pub.get_subscription_count() == 0
        node.destroy_node()
    finally:
        rclpy.shutdown()
        ctl.send_signal(signal.SIGINT)
        out = ctl.communicate(timeout=20)[0]
    assert 'reference generated for 1000000 ns, controller runs at 5000000 ns' in out, out
    assert 'only chunks for another sample period came (set the same sample_rate_hz' in out, out
