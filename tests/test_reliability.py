"""Nothing lost, nothing runs away: closed bags on every death, motion-safety trips."""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from helpers.procs import children
from helpers.cli import ROOT, xytable
from helpers.runs import encoder_samples_written


def _start_run(args, env):
    return subprocess.Popen([sys.executable, '-m', 'xytable_bringup.cli', 'run', *args], cwd=ROOT,
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


_children = children


def _kill_when(run, exe, ready, timeout=60):
    """SIGKILL the run's process `exe` once ready() holds; True if it was killed."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and run.poll() is None:
        if ready():
            for pid, cmd in _children(run).items():
                if exe.encode() in cmd:
                    os.kill(pid, signal.SIGKILL)
                    return True
        time.sleep(0.02)
    return False


def _written(bag, samples):
    """Ready once the recorder has written this many encoder samples."""
    return lambda: encoder_samples_written(bag) >= samples


def _started(run, exe, since=0.4):
    t0 = time.monotonic()
    return lambda: time.monotonic() - t0 > since and any(exe.encode() in c for c in _children(run).values())


PROCESSES = [('controller', 'controller_node', []), ('trajectory', 'trajectory_node', []),
             ('emulator', 'sim_node', []), ('driver', 'driver_node', ['--hardware', 'driver'])]
# coast-down: the table's end stop at x = 0.9 m trips the hardware in the first quarter circle;
# the run goes on at zero current with the fault latched
COAST = ['--set', 'hw_sim.travel_limits_m=[0.3,0.9,0.3,1.3]']


def test_node_killed_before_the_recorder_is_up_still_leaves_a_closed_bag(ros_env, tmp_path):
    """The trajectory killed the moment it exists, before the recorder has opened its bag
    (seen in a fresh-clone suite run: the supervisor's SIGINT reached a recorder that had not
    yet installed its signal handling, and the run left no bag): the supervisor lets the
    recorder come up, then stops it, and the bag is closed."""
    from xytable_analysis.bag_io import load_run
    bag = str(tmp_path / 'early')
    run = _start_run(['--cycles', '3', '--bag', bag], ros_env)
    assert _kill_when(run, 'trajectory_node', _started(run, 'trajectory_node', since=0.0))
    out, _ = run.communicate(timeout=120)
    assert run.returncode == 3 and 'trajectory node stopped before the run' in out, out
    assert os.path.exists(os.path.join(bag, 'metadata.yaml')), out
    load_run(bag)                   # opens without repair (it holds no sample)


@pytest.mark.parametrize('phase', ['start', 'run', 'coast'])
@pytest.mark.parametrize('label,exe,extra', PROCESSES, ids=[p[0] for p in PROCESSES])
def test_any_node_killed_in_any_phase_leaves_a_closed_complete_bag(label, exe, extra, phase,
                                                                    ros_env, tmp_path):
    from xytable_analysis.bag_io import load_run
    # 'run' and 'coast': the hardware holds its sample clock at that sample (the emulator's
    # pause_at_sample, the board's --hold-at-sample) and the kill lands there, however fast
    # the host; 'coast' is well after the end stop's trip (~sample 370)
    hold = {'start': None, 'run': 170, 'coast': 1350}[phase]
    board = (['--travel-limits 0.3 0.9 0.3 1.3'] if phase == 'coast' else []) + (
        [f'--hold-at-sample {hold}'] if hold is not None else [])
    if label == 'driver':
        extra = extra + (['--board-args', ' '.join(board)] if board else [])
    else:
        extra = extra + (COAST if phase == 'coast' else []) + (
            ['--set', f'hw_sim.pause_at_sample={hold}'] if hold is not None else [])
    bag = str(tmp_path / f'{label}_{phase}')
    run = _start_run(['--cycles', '3', '--bag', bag, *extra], ros_env)
    ready = _started(run, exe) if hold is None else _written(bag, hold + 1)
    if phase == 'run' and label not in ('emulator', 'driver'):
        # the held emulator goes on after the death, which then shows as it would (in 'coast'
        # the end stop's fault is latched already: the run ends at the death)
        from helpers.probe import Probe
        probe = Probe(ros_env)
        try:
            assert probe.lifecycle_state() == 'active'   # the hardware found before the kill
            assert _kill_when(run, exe, ready), f'{exe} not seen in phase {phase}'
            probe.trigger('resume')
        finally:
            probe.close()
    else:
        assert _kill_when(run, exe, ready), f'{exe} not seen in phase {phase}'
    out, _ = run.communicate(timeout=120)
    assert run.returncode == 3, out
    assert os.path.exists(os.path.join(bag, 'metadata.yaml')), out   # closed, no repair needed
    data = load_run(bag)
    s = data.encoder_sample
    if len(s):
        # every encoder sample up to the death is in the bag
        assert np.array_equal(s, np.arange(s[0], s[-1] + 1)), (s[:5], np.flatnonzero(np.diff(s) != 1))
    if phase == 'coast':
        assert np.any(data.encoder_status == 1), 'the hardware had tripped on the end stop'


def test_following_error_trips_to_zero_current_and_the_run_says_so(ros_env, tmp_path):
    """PD peaks at about 11 mm of error; a 4 mm following-error limit trips it in cycle 1."""
    from xytable_analysis.bag_io import load_run
    bag = str(tmp_path / 'fe')
    proc = xytable(['run', '--scenario', 'pd', '--cycles', '1', '--bag', bag,
                    '--set', 'controller.safety.following_error_m=[0.004,0.004]'], ros_env,
                   timeout=180)
    assert proc.returncode == 3, proc.stdout + proc.stderr
    assert 'following error' in proc.stderr and 'mm exceeds 4 mm' in proc.stderr
    data = load_run(bag)
    ctl = data.diagnostics['xytable_controller']
    assert ctl['safety_trip'].startswith('following error:')
    hw = data.diagnostics['xytable_hw_sim: amplifiers']
    assert hw['fault'] == 'True'                    # the amplifiers latched it too
    first = int(data.encoder_sample[data.encoder_status == 1].min())
    trip = int(ctl['safety_trip'].rsplit(' ', 1)[1])
    sp = dict(zip(data.state_sample.tolist(), map(tuple, data.da_command.tolist())))
    assert first > trip
    assert all(v == (0, 0) for k, v in sp.items() if k >= trip)   # zero current from the trip
    js = json.loads(xytable(['analyze', bag, '--json'], ros_env, check=True).stdout)
    assert all(r.get('faulted') for r in js['cycles_truth'])


def test_table_end_stop_trips_the_hardware_with_the_axis_and_value(ros_env, tmp_path):
    bag = str(tmp_path / 'endstop')
    proc = xytable(['run', '--cycles', '1', '--bag', bag, *COAST], ros_env, timeout=180)
    assert proc.returncode == 3, proc.stdout + proc.stderr
    assert 'travel limit' in proc.stderr and 'x = 0.9' in proc.stderr and 'end stop at 0.9 m' in proc.stderr


def test_board_end_stop_reaches_the_driver_with_the_axis(ros_env, tmp_path):
    """The driver path: the emulated board trips on its end stop and says why over the wire
    (protocol FAULT); the run exits 3 naming the travel limit and the axis."""
    bag = str(tmp_path / 'board_endstop')
    proc = xytable(['run', '--cycles', '1', '--hardware', 'driver', '--bag', bag, *COAST],
                   ros_env, timeout=180)
    assert proc.returncode == 3, proc.stdout + proc.stderr
    assert 'travel limit (end stop)' in proc.stderr and 'x = ' in proc.stderr, proc.stderr
    from xytable_analysis.bag_io import load_run
    data = load_run(bag)
    hw = data.diagnostics['xytable_hw_sim: amplifiers']
    assert hw['fault_reason'].startswith('travel limit (end stop)'), hw
    # the board stopped the axis on its stop at 0.9 m, and the driver reported that count
    from xytable_hw_sim.table2 import table2_axes
    x_axis = table2_axes()[0]
    stop = round((0.9 - x_axis.encoder_offset_m) / x_axis.encoder_scale_m_per_count)
    assert f'x = {stop} counts' in hw['fault_reason'], (stop, hw['fault_reason'])
    assert data.encoder_counts[data.encoder_status == 1][0, 0] == stop


def _zero_from_the_trip_and_latched(bag):
    """The controller's trip sample; checks: zero DA from it on (its states), the hardware's
    fault latched after it (encoder FAULT), zero current applied from then on (the truth),
    and every cycle from the trip's on left out of both tables."""
    from xytable_analysis.bag_io import load_run
    from xytable_analysis.metrics import cycles_from_encoder, cycles_from_truth
    data = load_run(bag)
    ctl = data.diagnostics['xytable_controller']
    trip = int(ctl['safety_trip'].rsplit(' ', 1)[1])
    sp = dict(zip(data.state_sample.tolist(), map(tuple, data.da_command.tolist())))
    assert all(v == (0, 0) for k, v in sp.items() if k >= trip)
    faulted = data.encoder_sample[data.encoder_status == 1]
    assert len(faulted) and int(faulted.min()) > trip, 'the hardware latched its fault'
    assert np.all(data.encoder_status[data.encoder_sample >= faulted.min()] != 0)   # latched
    applied = _truth_applied(bag)
    assert all(v == (0, 0) for k, v in applied.items() if k > trip + 1)
    enc, tru = cycles_from_encoder(data), cycles_from_truth(data)
    assert [r['cycle'] for r in enc if r.get('faulted')] == \
        [r['cycle'] for r in tru if r.get('faulted')] != []
    return data, trip


def _truth_applied(bag) -> dict:
    from pathlib import Path
    from rosbags.highlevel import AnyReader
    with AnyReader([Path(bag)]) as reader:
        conns = [c for c in reader.connections if c.topic == '/table/truth']
        return {m.sample: tuple(m.da_applied) for m in
                (reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=conns))}


def test_soft_travel_limit_trips_the_controller(ros_env, tmp_path):
    bag = str(tmp_path / 'soft')
    proc = xytable(['run', '--cycles', '1', '--bag', bag,
                    '--set', 'controller.safety.travel_max_m=[0.95,1.05]'], ros_env, timeout=180)
    assert proc.returncode == 3, proc.stdout + proc.stderr
    assert 'travel limit: x = 0.95' in proc.stderr and 'soft limits [0.55, 0.95] m' in proc.stderr
    data, trip = _zero_from_the_trip_and_latched(bag)
    assert data.diagnostics['xytable_controller']['safety_trip'].startswith('travel limit: x')


OBSTACLE = ['--set', 'hw_sim.fault.obstacle_axis=y', '--set', 'hw_sim.fault.obstacle_position_m=0.9',
            '--set', 'hw_sim.fault.obstacle_from_s=1.0']


def test_an_obstacle_trips_the_default_following_error_limit_before_any_end_stop(ros_env,
                                                                               tmp_path):
    """What the following-error limit (30 mm, the default) exists for: an obstacle blocks y at
    0.9 m (the reference goes on to 1.0 m). The controller trips on it soon after contact,
    with zero current from the trip; the hardware never reaches an end stop. With the limit
    out of the way (1 m) the same run pushes against the obstacle with a saturated DA
    converter for most of a second: what the limit prevents."""
    bag = str(tmp_path / 'obstacle')
    proc = xytable(['run', '--scenario', 'pd', '--cycles', '1', '--bag', bag, *OBSTACLE],
                   ros_env, timeout=180)
    assert proc.returncode == 3, proc.stdout + proc.stderr
    assert 'following error: y = ' in proc.stderr and 'exceeds 30 mm' in proc.stderr, proc.stderr
    assert 'travel limit' not in proc.stderr
    data, trip = _zero_from_the_trip_and_latched(bag)
    contact = _first_contact(data, 0.9)
    dt = data.sample_period_s
    assert contact is not None and 0 < (trip - contact) * dt < 0.5, (contact, trip)
    saturated_before_trip = int(np.sum(data.saturated[data.state_sample < trip][:, 1]))
    free = str(tmp_path / 'unlimited')
    xytable(['run', '--scenario', 'pd', '--cycles', '1', '--bag', free, *OBSTACLE, '--set',
             'controller.safety.following_error_m=[1.0,1.0]'], ros_env, timeout=180, check=True)
    from xytable_analysis.bag_io import load_run
    pushed = int(np.sum(load_run(free).saturated[:, 1]))
    assert pushed * dt > 0.5 and pushed > 10 * max(saturated_before_trip, 1), \
        (pushed, saturated_before_trip)


def _first_contact(data, at_m):
    """The first sample at which the truth has y on the obstacle."""
    hit = np.where(np.isclose(data.truth_position[:, 1], at_m, atol=1e-12))[0]
    return int(data.truth_sample[hit[0]]) if len(hit) else None


def test_supervisor_lets_a_starting_recorder_open_its_bag_before_stopping_it(tmp_path):
    """The cause of the early-death flake, isolated: a recorder process that is still starting
    (no signal handling yet) must not get the SIGINT before it logged that its bag is open."""
    from xytable_bringup.graph.nodes import Graph
    from xytable_bringup.graph.processes import await_recorder
    log = tmp_path / 'recorder.log'
    marker = tmp_path / 'closed'
    child = subprocess.Popen([sys.executable, '-c', (
        'import signal, sys, time\n'
        'time.sleep(0.8)                      # imports: no handler yet\n'
        f'signal.signal(signal.SIGINT, lambda *a: (open({str(marker)!r}, "w").close(), sys.exit(0)))\n'
        'print("[INFO] recording 7 topics to bag", flush=True)\n'
        'time.sleep(60)\n')], stdout=open(log, 'w'), stderr=subprocess.STDOUT)

    class Proc:
        label = 'recorder'

        @property
        def returncode(self):
            return child.poll()

        def log_tail(self, lines=15):
            return log.read_text()
    graph = Graph()
    graph.nodes.append(Proc())
    try:
        await_recorder(graph)
        child.send_signal(signal.SIGINT)
        assert child.wait(timeout=10) == 0
        assert marker.exists(), 'the recorder was stopped before it could close its bag'
    finally:
        if child.poll() is None:
            child.kill()


def test_a_node_that_hangs_after_a_complete_run_is_killed_and_named(ros_env, tmp_path):
    """The trajectory stops responding once the run is under way (SIGSTOP: it then ignores
    SIGINT and SIGTERM, as a process blocked in a call that never returns does; seen twice in
    fresh-clone suites at the end of a run). Its reference is all published ahead
    (lookahead_s covers the run), so the run completes. The supervisor kills it in the final
    stop and says so; the bag is closed and complete, and the exit code is 0."""
    bag = str(tmp_path / 'hung')
    run = _start_run(['--scenario', 'pd', '--cycles', '1', '--seed', '2', '--bag', bag,
                      '--set', 'trajectory.lookahead_s=30'], ros_env)
    stopped = None
    deadline = time.monotonic() + 60
    while run.poll() is None and stopped is None and time.monotonic() < deadline:
        if _written(bag, 110)():
            stopped = next((p for p, c in _children(run).items() if b'trajectory_node' in c), None)
            if stopped is not None:
                os.kill(stopped, signal.SIGSTOP)
        time.sleep(0.02)
    assert stopped is not None
    out, _ = run.communicate(timeout=120)
    assert run.returncode == 0, out
    assert 'trajectory did not exit' in out and 'was killed' in out, out
    assert os.path.join(bag, 'xytable', 'trajectory.log') in out, out
    summary = json.loads(xytable(['analyze', bag, '--json'], ros_env, check=True).stdout)
    assert summary['encoder_gaps'] == 0 and len(summary['cycles_truth']) == 1, summary
