"""Realtime mode judged as its user judges it: tracking against lockstep for the same seed."""
import json
import os
import signal
import subprocess
import sys
import time

from helpers.cli import ROOT, xytable
from helpers.procs import children


def _summary(bag, env):
    return json.loads(xytable(['analyze', bag, '--json'], env, check=True).stdout)


def _last_cycle_y_max(summary):
    rows = [r for r in summary['cycles_truth'] if not r.get('faulted')]
    assert rows and len(rows) == len(summary['cycles_truth']), summary['cycles_truth']
    return rows[-1]['y_max_mm']


def test_headline_in_realtime_tracks_like_lockstep(reference_runs, ros_env, tmp_path):
    """Full adaptive from unknown parameters (the headline) at 200 Hz on the wall clock: the
    last cycle's y max is within 1.25x of the lockstep run with the same seed (the realtime
    study's target; PD-level control is ~35x, a diverged adaptation ~100x), and nearly every
    setpoint came on time: late and missing together at most 1 % of the samples."""
    bag = str(tmp_path / 'rt')
    proc = xytable(['run', '--mode', 'realtime', '--cycles', '2', '--seed', '5', '--bag', bag],
                   ros_env, timeout=180)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    rt, ls = _summary(bag, ros_env), _summary(reference_runs['adaptive'], ros_env)
    ratio = _last_cycle_y_max(rt) / _last_cycle_y_max(ls)
    assert ratio <= 1.25, (ratio, rt['cycles_truth'], rt['hardware'], rt['controller'])
    hw = rt['hardware']
    late, missing = int(hw['late']), int(hw['missing'])
    assert late + missing <= 0.01 * rt['samples'], hw
    # every instant was sampled and published: no index gap in the bag, and the controller
    # never had to hold zero output
    assert rt['encoder_gaps'] == 0, rt['hardware']
    assert rt['controller']['held'] == '0', (rt['controller'], _held_lines(bag))


def _median_error_ratio(bag: str, lockstep_bag: str, skip_from: list, skip_n: int) -> float:
    """The median |true y error| over the last cycle, realtime / lockstep, over the same
    samples of each: all but the skip_n samples from each sample in skip_from."""
    import numpy as np
    from xytable_analysis.bag_io import load_run
    from xytable_analysis.metrics import truth_error
    out = []
    for b in (bag, lockstep_bag):
        sample, phase, cycle, err = truth_error(load_run(b))
        keep = (phase == 1) & (cycle == cycle.max())
        for k in skip_from:
            keep &= ~((sample >= k) & (sample < k + skip_n))
        out.append(float(np.median(np.abs(err[keep, 1]))))
    return out[0] / out[1]


def _held_lines(bag: str) -> list[str]:
    """The controller log's lines on held samples (which sample, why), for a failure's message."""
    with open(os.path.join(bag, 'xytable', 'controller.log'), encoding='utf-8') as f:
        return [line.strip() for line in f if 'holding zero' in line or 'reference' in line]


def _stall_at_samples(run, exe: bytes, env, first: int, every: int, count: int,
                      stall_s: float) -> list[int]:
    """SIGSTOP the run's node process ``exe`` for stall_s at the instants of samples first,
    first + every, ... (count stalls), then let the run end; the samples stalled at.

    The instants come from the sample clock itself: a realtime encoder message's stamp is its
    instant t_k = t_0 + k Ts in system time (sim_node), so one message read by a subscriber of
    the test's own fixes them all. Stalls at fixed samples land at the same phases of the
    circle in every run, so what they cost is the same each time; stalls every 0.4 s of the
    test's own clock landed at random phases, and the last cycle's median error ratio spread
    over 1.04-1.59 in runs of one commit. The last stall ends well before the run does: a
    node stopped during its shutdown once left the run waiting for over a minute."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from xytable_common.qos import REALTIME_ENCODER_QOS
    from xytable_contract.topics import ENCODER_TOPIC
    from xytable_msgs.msg import EncoderSample
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(env['ROS_DOMAIN_ID']))
    node = rclpy.create_node('stall_clock', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    seen: list = []
    pid, stalled = None, []
    try:
        deadline = time.monotonic() + 120.0
        # This subscriber joins only after the controller's: the hardware starts sampling
        # once it has its required subscribers on the encoder topic, and one of the test's
        # own must not be counted for the controller (which subscribes once it holds the
        # reference; a slow discovery once let the run start 1.5 s before it did, and the
        # hardware's watchdog tripped).
        while not any(i.node_name == 'xytable_controller'
                      for i in node.get_subscriptions_info_by_topic(ENCODER_TOPIC)):
            assert run.poll() is None, 'the run ended before the controller subscribed'
            assert time.monotonic() < deadline, 'the controller did not subscribe within 120 s'
            executor.spin_once(timeout_sec=0.05)
        node.create_subscription(EncoderSample, ENCODER_TOPIC,
                                 lambda m: seen.append(m), REALTIME_ENCODER_QOS)
        while not seen or pid is None:
            assert run.poll() is None, 'the run ended before its first encoder sample was seen'
            assert time.monotonic() < deadline, 'no encoder sample within 120 s'
            executor.spin_once(timeout_sec=0.05)
            if pid is None:
                pid = next((p for p, cmd in children(run).items() if exe in cmd), None)
        msg = seen[-1]
        period_s = msg.sample_period_ns * 1e-9
        t0 = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9 - int(msg.sample) * period_s
        for k in range(first, first + every * count, every):
            wait = t0 + k * period_s - time.time()
            if wait < 0:               # the run was seen late: no stall at a wrong instant
                continue
            time.sleep(wait)
            try:
                os.kill(pid, signal.SIGSTOP)
                time.sleep(stall_s)
                os.kill(pid, signal.SIGCONT)
            except ProcessLookupError:
                break
            stalled.append(k)
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
    return stalled


def test_a_stalled_controller_acts_on_the_newest_sample_and_holds_nothing(reference_runs,
                                                                           ros_env, tmp_path):
    """The controller's process stops for 25 ms (5 samples at 200 Hz) every 85 samples
    (0.425 s), a host stall: the samples of each stall arrive together afterwards. The
    controller acts on the newest and its Kalman filter takes the older ones (counted stale),
    so no stall is a gap longer than max_bridged_samples (3): nothing is held, and the loop
    stays in control.
    (With the stall's samples lost, 4 missing > 3: zero output after every stall.)
    The hardware watchdog is set to 0.2 s so that a stall stretched by a loaded test host
    cannot trip it; what is tested is the controller's input path."""
    bag = str(tmp_path / 'stalled')
    run = subprocess.Popen(
        [sys.executable, '-m', 'xytable_bringup.cli', 'run', '--mode', 'realtime', '--cycles', '2',
         '--seed', '5', '--bag', bag, '--set', 'hw_sim.setpoint_timeout_s=0.2'],
        cwd=ROOT, env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    stalled = _stall_at_samples(run, b'controller_node', ros_env, first=200, every=85, count=14,
                                stall_s=0.025)
    stalls = len(stalled)
    try:
        out, _ = run.communicate(timeout=60)
    except subprocess.TimeoutExpired:          # where it waits: every thread's stack
        run.send_signal(signal.SIGUSR1)
        time.sleep(2.0)
        run.kill()
        out, _ = run.communicate(timeout=30)
        raise AssertionError(f'the run did not end within 60 s of its last stall:\n{out}')
    assert run.returncode == 0, out
    assert stalls >= 10, stalled
    rt, ls = _summary(bag, ros_env), _summary(reference_runs['adaptive'], ros_env)
    ctl = rt['controller']
    assert ctl['held'] == '0' and ctl['long_gaps'] == '0', ctl
    assert int(ctl['stale']) >= 2 * stalls, ctl          # each stall: a burst, observed
    # Between stalls the loop tracks as in lockstep: from 0.2 s (40 samples) after each stall
    # to the next, the median error of the last cycle is within 1.3x of lockstep's over the
    # same samples (measured 0.91-1.14 in 24 runs: idle, with a busy loop on each core, and
    # on one core; over the whole cycle, stalls included, 1.14-1.44 in eight loaded runs: the
    # stalls' bumps against lockstep's median of 0.06 mm).
    # What one stall costs at most: at a y reversal, the setpoint from before the stall stays
    # applied through it and one more sample, so the Coulomb compensation is wrong by 2 a_c
    # for t = 30 ms: at most (2 a_c / m) t^2 / 2 (Table 2: 2.6 mm); the worst cycle may
    # exceed lockstep's by that (measured +0.13 to +0.55 mm). PD-level control is ~35x
    # lockstep's 0.3 mm.
    from xytable_hw_sim.table2 import table2_axes
    y = table2_axes()[1]
    t = 0.025 + 0.005
    one_stall_m = 0.5 * (y.coulomb_pos_n + y.coulomb_neg_n) / y.mass_kg * t * t
    between = _median_error_ratio(bag, reference_runs['adaptive'], stalled, 40)
    assert between <= 1.3, (between, stalled, ctl)
    excess = _last_cycle_y_max(rt) - _last_cycle_y_max(ls)
    assert excess <= one_stall_m * 1e3, (excess, one_stall_m, rt['cycles_truth'], ctl)
