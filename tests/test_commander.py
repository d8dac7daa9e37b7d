"""One commander: a second setpoint publisher during a realtime run latches a fault that names
it, the table stops, none of its setpoints is applied, and the fault's reset (the managed
hardware's deactivate -> activate) arms only through the commander handshake
(xytable_contract.commander)."""
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from helpers.cli import ROOT

ROGUE_DA = 2000           # the rogue's y setpoint [DA counts] (x 0)


def _coast_bounds(v0):
    """How long, and how far, an axis moving at v0 [m/s] may coast at zero current: Coulomb
    friction less the periodic amplitude (Table 2) decelerates it at least (a_c - b_p) / m
    (viscous friction only adds); 10 % and two samples of margin."""
    from xytable_hw_sim.table2 import table2_axes
    out = []
    for p, v in zip(table2_axes(), v0):
        a_min = (min(p.coulomb_pos_n, p.coulomb_neg_n)
                 - max(p.periodic_pos_n, p.periodic_neg_n)) / p.mass_kg
        out.append((1.1 * abs(v) / a_min, 1.1 * v * v / (2 * a_min)))
    return out


def _lines(proc, out):
    for line in proc.stdout:
        out.append(line)


def _wait_for(out, text, timeout):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if any(text in line for line in out):
            return True
        time.sleep(0.05)
    return False


def _truth(bag):
    from rosbags.highlevel import AnyReader
    rows = []
    with AnyReader([Path(bag)]) as reader:
        conns = [c for c in reader.connections if c.topic == '/table/truth']
        for c, _, raw in reader.messages(connections=conns):
            m = reader.deserialize(raw, c.msgtype)
            rows.append((m.sample, *m.position, *m.velocity, *m.da_applied))
    a = np.array(sorted(set(rows)))
    return a[:, 0].astype(int), a[:, 1:3], a[:, 3:5], a[:, 5:7].astype(int)


def _lifecycle(node, transition, timeout=10.0) -> bool:
    """A lifecycle transition of the hardware (as ``ros2 lifecycle set`` asks it)."""
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState
    import rclpy
    cli = node.create_client(ChangeState, '/xytable_hw_sim/change_state')
    assert cli.wait_for_service(timeout_sec=timeout)
    fut = cli.call_async(ChangeState.Request(transition=Transition(label=transition)))
    deadline = time.monotonic() + timeout
    while not fut.done() and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_client(cli)
    assert fut.done(), f'{transition}: no answer within {timeout} s'
    return bool(fut.result().success)


@pytest.mark.parametrize('hardware', ['emulator', 'driver'])
def test_a_rogue_publisher_is_named_the_table_stops_and_only_the_commander_reactivates(
        ros_env, tmp_path, hardware):
    import rclpy
    from xytable_common.qos import REALTIME_ENCODER_QOS, REALTIME_SETPOINT_QOS
    from xytable_contract.topics import ENCODER_TOPIC, SETPOINT_TOPIC
    from xytable_msgs.msg import AmplifierSetpoint, EncoderSample
    bag = str(tmp_path / 'rogue')
    run = subprocess.Popen([sys.executable, '-m', 'xytable_bringup.cli', 'run', '--mode',
                            'realtime', '--scenario', 'full-adaptive', '--cycles', '3', '--bag',
                            bag, '--hardware', hardware], cwd=ROOT, env=ros_env, stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True)
    out: list[str] = []
    threading.Thread(target=_lines, args=(run, out), daemon=True).start()
    rclpy.init(domain_id=int(ros_env['ROS_DOMAIN_ID']))
    try:
        # sampling has started (the progress line says 'running'; before, it says 'waiting for
        # the graph', which a start slowed by DDS discovery prints for seconds: a rogue that
        # came then was refused at the arming, and the run never armed beside it)
        assert _wait_for(out, ', running, ', 60), ''.join(out)
        time.sleep(1.5)
        node = rclpy.create_node('xytable_rogue')
        pub = node.create_publisher(AmplifierSetpoint, SETPOINT_TOPIC,
                                    REALTIME_SETPOINT_QOS)

        def answer(msg):
            pub.publish(AmplifierSetpoint(sample=msg.sample + 2, x_da=0, y_da=ROGUE_DA))
        sub = node.create_subscription(EncoderSample, ENCODER_TOPIC, answer,
                                       REALTIME_ENCODER_QOS)
        deadline = time.monotonic() + 30.0      # the hardware's setpoint subscription matched
        while pub.get_subscription_count() < 1:
            rclpy.spin_once(node, timeout_sec=0.01)
            assert time.monotonic() < deadline, 'the rogue never matched the hardware'
        end = time.monotonic() + 1.5
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.01)
        deactivated = _lifecycle(node, 'deactivate')
        refused = not _lifecycle(node, 'activate')    # the rogue is still on the topic
        node.destroy_subscription(sub)
        node.destroy_publisher(pub)
        time.sleep(1.0)                      # the graph forgets it
        accepted = _lifecycle(node, 'activate')
        node.destroy_node()
    finally:
        rclpy.shutdown()
    run.wait(timeout=120)
    text = ''.join(out)
    assert run.returncode == 3, text
    assert deactivated and refused and accepted
    log = open(os.path.join(bag, 'xytable', 'hardware.log'), encoding='utf-8').read()
    assert re.search(r'activate refused: .*/xytable_rogue', log), log[-3000:]
    assert re.search(r'activate: .* for the commander /xytable_controller', log), log[-3000:]
    # named at once, or once the graph knows its node's name (an endpoint can come first)
    assert re.search(r'intruder on table/setpoint( identified)?: /xytable_rogue', log), log[-3000:]

    from xytable_analysis.bag_io import load_run
    data = load_run(bag)
    hw = data.diagnostics['xytable_hw_sim: amplifiers']
    assert int(hw['intrusions']) >= 1 and hw['commander'].startswith('/xytable_controller'), hw
    assert hw['intruders'].startswith('/xytable_rogue (gid '), hw
    first_fault = int(data.encoder_sample[data.encoder_status == 1].min())
    if hardware == 'driver':             # a driver run has no truth topic: the coast is
        return                           # checked on the emulator
    sample, pos, vel, da = _truth(bag)
    dt = data.sample_period_s
    assert not np.any((da[:, 0] == 0) & (da[:, 1] == ROGUE_DA)), 'a rogue setpoint was applied'
    after = sample > first_fault
    i0 = int(np.searchsorted(sample, first_fault))
    for axis, (t_max, d_max) in enumerate(_coast_bounds(vel[i0])):
        window = after & (sample <= first_fault + int(t_max / dt) + 2)
        assert np.all(da[window] == 0), 'zero current after the fault'
        rest = window & (vel[:, axis] == 0.0)
        assert np.any(rest), f'axis {axis} still moving {t_max:.2f} s after the fault'
        stop = int(np.searchsorted(sample, sample[rest][0]))
        travel = np.max(np.abs(pos[i0:stop + 1, axis] - pos[i0, axis]))
        assert travel <= d_max + 1e-4, (axis, travel, d_max)
    assert np.all((pos > 0.3) & (pos < 1.3)), 'never on an end stop'
