"""Realtime mode judged as its user judges it: tracking against lockstep for the same seed."""
import json
import os
import signal
import subprocess
import sys
import time

from helpers.cli import ROOT, xytable
from helpers.procs import children
from helpers.runs import encoder_samples_written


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


def _median_error_ratio(bag: str, lockstep_bag: str) -> float:
    """The median |true y error| over the last cycle, realtime / lockstep."""
    import numpy as np
    from xytable_analysis.bag_io import load_run
    from xytable_analysis.metrics import truth_error
    out = []
    for b in (bag, lockstep_bag):
        _sample, phase, cycle, err = truth_error(load_run(b))
        last = (phase == 1) & (cycle == cycle.max())
        out.append(float(np.median(np.abs(err[last, 1]))))
    return out[0] / out[1]


def _held_lines(bag: str) -> list[str]:
    """The controller log's lines on held samples (which sample, why), for a failure's message."""
    with open(os.path.join(bag, 'xytable', 'controller.log'), encoding='utf-8') as f:
        return [line.strip() for line in f if 'holding zero' in line or 'reference' in line]


def _stall_while_running(run, exe: bytes, bag: str, stall_s: float, every_s: float,
                         window_s: float) -> int:
    """SIGSTOP the run's node process ``exe`` for stall_s every every_s during window_s from
    the start of sampling (the bag has grown), then let the run end; the number of stalls.
    The window ends before the run does: a node stopped during its shutdown once left the
    run waiting for over a minute after it had finished (seen once in 25 runs)."""
    pid, stalls, started = None, 0, None
    while run.poll() is None:
        if pid is None:
            pid = next((p for p, cmd in children(run).items() if exe in cmd), None)
        if started is None and encoder_samples_written(bag) >= 120:   # ~0.6 s in
            started = time.monotonic()
        if pid is not None and started is not None and time.monotonic() - started < window_s:
            try:
                os.kill(pid, signal.SIGSTOP)
                time.sleep(stall_s)
                os.kill(pid, signal.SIGCONT)
            except ProcessLookupError:
                break
            stalls += 1
        time.sleep(every_s)
    return stalls


def test_a_stalled_controller_acts_on_the_newest_sample_and_holds_nothing(reference_runs,
                                                                           ros_env, tmp_path):
    """The controller's process stops for 25 ms (5 samples at 200 Hz) every 0.4 s, a host
    stall: the samples of each stall arrive together afterwards. The controller acts on the
    newest and its Kalman filter takes the older ones (counted stale), so no stall is a gap
    longer than max_bridged_samples (3): nothing is held, and the loop stays in control.
    (With the stall's samples lost, 4 missing > 3: zero output after every stall.)
    The hardware watchdog is set to 0.2 s so that a stall stretched by a loaded test host
    cannot trip it; what is tested is the controller's input path."""
    bag = str(tmp_path / 'stalled')
    run = subprocess.Popen(
        [sys.executable, '-m', 'xytable_bringup.cli', 'run', '--mode', 'realtime', '--cycles', '2',
         '--seed', '5', '--bag', bag, '--set', 'hw_sim.setpoint_timeout_s=0.2'],
        cwd=ROOT, env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    stalls = _stall_while_running(run, b'controller_node', bag, 0.025, 0.4, window_s=6.0)
    try:
        out, _ = run.communicate(timeout=60)
    except subprocess.TimeoutExpired:          # where it waits: every thread's stack
        run.send_signal(signal.SIGUSR1)
        time.sleep(2.0)
        run.kill()
        out, _ = run.communicate(timeout=30)
        raise AssertionError(f'the run did not end within 60 s of its last stall:\n{out}')
    assert run.returncode == 0, out
    assert stalls >= 10, stalls
    rt, ls = _summary(bag, ros_env), _summary(reference_runs['adaptive'], ros_env)
    ctl = rt['controller']
    assert ctl['held'] == '0' and ctl['long_gaps'] == '0', ctl
    assert int(ctl['stale']) >= 2 * stalls, ctl          # each stall: a burst, observed
    # Between stalls the loop tracks as in lockstep: the median error of the last cycle is
    # within 1.5x of lockstep's (measured 1.04-1.31 in five runs). What one stall costs at
    # most: at a y reversal, the setpoint from before the stall stays applied through it and
    # one more sample, so the Coulomb compensation is wrong by 2 a_c for t = 30 ms: at most
    # (2 a_c / m) t^2 / 2 (Table 2: 2.6 mm); the worst cycle may exceed lockstep's by that
    # (measured +0.04 to +1.0 mm). PD-level control is ~35x lockstep's 0.3 mm.
    from xytable_hw_sim.table2 import table2_axes
    y = table2_axes()[1]
    t = 0.025 + 0.005
    one_stall_m = 0.5 * (y.coulomb_pos_n + y.coulomb_neg_n) / y.mass_kg * t * t
    assert _median_error_ratio(bag, reference_runs['adaptive']) <= 1.5
    excess = _last_cycle_y_max(rt) - _last_cycle_y_max(ls)
    assert excess <= one_stall_m * 1e3, (excess, one_stall_m, rt['cycles_truth'], ctl)
