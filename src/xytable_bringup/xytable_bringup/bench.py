"""``./xytable bench``: how fast the rig goes, beside the machine's own limits.

Measures (and prints as a BENCHMARKS.md-ready table):

* cores: per-sample cost of the plant step, the Kalman filter and the controller update (the
  adaptive law is the update minus the two filters), and the headless closed loop (cores only)
  in simulated seconds per wall second at 1 kHz;
* lockstep: closed-loop samples per second through the full graph (recorder included) at
  200 Hz and 1 kHz, the real-time factor, and the ratio to a raw rclpy two-process ping-pong
  measured in the same run (the figure of merit);
* realtime, judged as its user judges it: full-adaptive on the wall clock against the same
  run in lockstep (same seed), at 200 Hz and 1 kHz — the tracking ratio (y max of the last
  cycle, realtime / lockstep), late and missing setpoints, the latency from the sample instant
  t_k to the arrival of setpoint k+1 (p50/p99), checked against the counters: every instant
  without an on-time setpoint is either a setpoint that arrived after its instant
  (latency > Ts) or one the controller never sent (a sample it bridged, or superseded by a
  newer one in a burst: stale);
  sample-timer jitter, sampling lateness, CPU per node;
* ``--realtime-study``: the same ratio for several scenarios, seeds and the driver path;
* bags: recorder messages per second with no loss; ``analyze`` time of the 60 s 1 kHz bag.

Targets are reported, never asserted.
"""
from __future__ import annotations

import json
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np
import yaml
from xytable_contract.codes import HARDWARE_STATUS


def _per_call_us(fn, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n * 1e6


def core_costs() -> dict:
    """Per-sample costs of the cores [us] and the headless RTF at 1 kHz."""
    from xytable_bringup.headless import run_headless
    from xytable_control.controller import XYTableController
    from xytable_control.settings import controller_config_from_params, default_controller_params
    from xytable_hw_sim.plant import RigParams, XYTablePlant
    from xytable_hw_sim.table2 import table2_axes
    x, y = table2_axes()
    plant = XYTablePlant(RigParams(x, y, 0.001), 1, (0.8, 0.8))
    k = [0]

    def plant_step():
        k[0] += 1
        plant.step(int(800 * np.sin(0.01 * k[0])), int(300 * np.cos(0.013 * k[0])))
    p = default_controller_params()
    p['sample_rate_hz'] = 1000.0
    ctrl = XYTableController(controller_config_from_params(p), (0.8, 0.8))
    kf = ctrl.filters[0]

    def kalman():
        kf.correct(0.8)
        kf.predict(1.0)

    def update():
        ctrl.update((147833, -22700), (0.8, 0.8), (0.1, -0.1), (0.5, 0.2))
    plant_us = _per_call_us(plant_step, 20000)
    kalman_us = _per_call_us(kalman, 20000) * 2      # both axes
    update_us = _per_call_us(update, 20000)
    r = run_headless({}, {'cycles': 2}, sample_rate_hz=1000.0)
    simulated = len(r.cycle) / 1000.0
    t0 = time.perf_counter()
    rj = run_headless({}, {'cycles': 2}, sample_rate_hz=1000.0, engine='numba')
    first_call_s = time.perf_counter() - t0        # numba: compile, or load the cache
    return {'plant_step_us': plant_us, 'kalman_us': kalman_us, 'controller_update_us': update_us,
            'adaptive_law_us': max(0.0, update_us - kalman_us),
            'headless_rtf_1khz': simulated / rj.wall_s,
            'headless_rtf_1khz_python': simulated / r.wall_s,
            'headless_us_per_sample_1khz': rj.wall_s / len(rj.cycle) * 1e6,
            'headless_numba_first_call_s': first_call_s}


def pingpong(env: dict, n: int = 5000) -> dict:
    """The raw two-process rclpy ping-pong rate with the rig's message types."""
    pong = subprocess.Popen([sys.executable, '-m', 'xytable_bringup.pingpong', 'pong', '120'],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        out = subprocess.run([sys.executable, '-m', 'xytable_bringup.pingpong', 'ping', str(n)],
                             env=env, capture_output=True, text=True, timeout=180)
        return json.loads(out.stdout.strip().splitlines()[-1])
    finally:
        pong.kill()
        pong.wait()


_LOG_T = re.compile(r'\[(\d+\.\d+)\]')


def _sampling_window(bag: str) -> float:
    """Wall time from 'sampling started' to 'finished' in the emulator's log [s] (the rig's
    log when composed)."""
    t_start = t_end = None
    log = os.path.join(bag, 'xytable', 'emulator.log')
    if not os.path.exists(log):
        log = os.path.join(bag, 'xytable', 'rig.log')
    with open(log, encoding='utf-8') as fh:
        for line in fh:
            m = _LOG_T.search(line)
            if not m:
                continue
            if 'sampling started' in line:
                t_start = float(m.group(1))
            elif 'finished after' in line:
                t_end = float(m.group(1))
    if t_start is None or t_end is None:
        raise RuntimeError(f'{bag}: emulator log lacks the start or end of sampling')
    return t_end - t_start


def steal_s() -> float:
    """CPU time the hypervisor took from this VM so far, all CPUs (/proc/stat 'steal') [s]."""
    try:
        with open('/proc/stat', encoding='ascii') as fh:
            fields = fh.readline().split()
        return int(fields[8]) / os.sysconf('SC_CLK_TCK')
    except (OSError, IndexError, ValueError):
        return float('nan')


def graph_run(env: dict, out_dir: str, name: str, rate: float, cycles: int, mode: str,
              scenario: str | None = None, seed: int = 1, hardware: str = 'emulator',
              compose: bool = False) -> dict:
    """One ./xytable run; returns its timing, counters, tracking and the bag path."""
    from xytable_analysis.bag_io import load_run
    from xytable_analysis.metrics import cycles_from_truth, cycles_from_encoder
    bag = os.path.join(out_dir, name)
    cmd = [sys.executable, '-m', 'xytable_bringup.cli', 'run', '--cycles', str(cycles),
           '--sample-rate', f'{rate:g}', '--mode', mode, '--bag', bag, '--seed', str(seed),
           '--hardware', hardware] + (['--scenario', scenario] if scenario else []) + (
               ['--compose'] if compose else [])
    t0, steal0 = time.perf_counter(), steal_s()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=1800)
    command_s = time.perf_counter() - t0
    stolen = steal_s() - steal0
    if proc.returncode != 0:
        raise RunFailed(name, proc.stderr, *_keep_failed(bag))
    window = _sampling_window(bag)
    run = load_run(bag)
    hw = run.diagnostics.get(HARDWARE_STATUS, {})
    ctl = run.diagnostics.get('xytable_controller', {})
    with open(os.path.join(bag, 'xytable', 'cpu.yaml'), encoding='utf-8') as fh:
        cpu = yaml.safe_load(fh)
    samples = int(hw.get('sample', len(run.encoder_sample)))
    total_msgs = sum(run.topics.values())
    rows = cycles_from_truth(run) or cycles_from_encoder(run)
    return {'bag': bag, 'samples': samples, 'wall_s': window, 'samples_per_s': samples / window,
            'rtf': samples / rate / window, 'messages': total_msgs, 'command_s': command_s,
            # the hypervisor's share of the run (all cores x command_s is what there was)
            'steal_fraction': stolen / ((os.cpu_count() or 1) * command_s),
            'messages_per_s': total_msgs / window,
            # every instant 0..samples is published: those not in the bag are lost
            'lost_encoder_samples': samples + 1 - len(run.encoder_sample),
            'last_cycle_y_max_mm': (rows[-1].get('y_max_mm') if rows else None),
            'faulted': any(r.get('faulted') for r in rows),
            'late': int(hw.get('late', 0)), 'missing': int(hw.get('missing', 0)),
            'on_time': int(hw.get('on_time', 0)),
            'latency_over_period': int(hw.get('latency_over_period', 0)),
            'bridged': int(ctl.get('bridged', 0)), 'held': int(ctl.get('held', 0)),
            'stale': int(ctl.get('stale', 0)),
            'overruns': int(hw.get('overruns', 0)),
            'lateness_p99_us': float(hw.get('lateness_p99_us', 'nan')),
            'lateness_max_us': float(hw.get('lateness_max_us', 'nan')),
            'jitter_p50_us': float(hw.get('period_jitter_p50_us', 'nan')),
            'jitter_p99_us': float(hw.get('period_jitter_p99_us', 'nan')),
            'jitter_max_us': float(hw.get('period_jitter_max_us', 'nan')),
            'latency_p50_us': float(hw.get('latency_p50_us', 'nan')),
            'latency_p99_us': float(hw.get('latency_p99_us', 'nan')),
            'timing': run_timing(hw, ctl),
            'cpu_s': cpu, 'cpu_percent': {k: 100.0 * v / window for k, v in cpu.items()}}


class RunFailed(RuntimeError):
    """A bench run that exited non-zero: its output's tail, where its bag was kept, and the
    timing its diagnostics had recorded (run_timing)."""

    def __init__(self, name: str, stderr: str, kept: str | None, timing: dict) -> None:
        super().__init__(f'bench run {name} failed (bag kept: {kept or "none"}):\n'
                         f'{stderr[-2000:]}')
        self.kept, self.timing = kept, timing


def run_timing(hw: dict, ctl: dict) -> dict:
    """Where a run's time went: the hardware's and the controller's diagnostics named in
    xytable_analysis.metrics.TIMING_KEYS, as numbers (None where not reported)."""
    from xytable_analysis.metrics import TIMING_KEYS
    out = {}
    for values, keys in ((hw, TIMING_KEYS['hardware']), (ctl, TIMING_KEYS['controller'])):
        for key in keys:
            try:
                out[key] = float(values[key])
            except (KeyError, TypeError, ValueError):
                out[key] = None
    return out


def _keep_failed(bag: str) -> tuple[str | None, dict]:
    """A failed run's bag moved out of the bench's temporary directory to
    runs/bench-failed/ (kept for a look: where did the time go), with its run_timing."""
    from xytable_analysis.bag_io import load_run
    from xytable_bringup.run import repo_root
    if not os.path.isdir(bag):
        return None, {}
    timing: dict = {}
    try:
        run = load_run(bag)
        timing = run_timing(run.diagnostics.get(HARDWARE_STATUS, {}),
                            run.diagnostics.get('xytable_controller', {}))
    except Exception:  # noqa: BLE001 - a bag a crash left unreadable is kept all the same
        pass
    kept = os.path.join(repo_root(), 'runs', 'bench-failed',
                        f'{time.strftime("%Y%m%d-%H%M%S")}_{os.path.basename(bag)}')
    os.makedirs(os.path.dirname(kept), exist_ok=True)
    shutil.move(bag, kept)
    return kept, timing


def tracking_pair(env: dict, out_dir: str, rate: float, cycles: int, scenario: str, seed: int,
                  hardware: str = 'emulator') -> dict:
    """The same run in realtime and in lockstep; the ratio of their last-cycle y max."""
    name = f'{scenario}_{rate:g}hz_s{seed}_{hardware}'
    rt = graph_run(env, out_dir, f'rt_{name}', rate, cycles, 'realtime', scenario, seed, hardware)
    ls = graph_run(env, out_dir, f'ls_{name}', rate, cycles, 'lockstep', scenario, seed, hardware)
    ok = not rt['faulted'] and rt['last_cycle_y_max_mm'] and ls['last_cycle_y_max_mm']
    return {'realtime': rt, 'lockstep': ls,
            'ratio': rt['last_cycle_y_max_mm'] / ls['last_cycle_y_max_mm'] if ok else float('inf')}


def realtime_study(seeds=(1, 2, 3), log=print) -> dict:
    """Realtime/lockstep tracking ratio over scenarios, seeds, rates and the driver path."""
    env = dict(os.environ, ROS_DOMAIN_ID=os.environ.get('XYTABLE_BENCH_DOMAIN', '88'),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    out_dir = tempfile.mkdtemp(prefix='xytable-rtstudy-')
    # the host's own floor at the study's start and end: a sleeping SCHED_FIFO thread's
    # lateness at 1 kHz with the wake-up latency request the runs hold (nothing else running)
    floor = [wakeup_latency(env, 5000, ('latency0',))['latency0']]
    cases = [('full-adaptive', 200.0, 'emulator'), ('full-unknown-adaptive', 200.0, 'emulator'),
             ('pd', 200.0, 'emulator'), ('full-adaptive', 1000.0, 'emulator'),
             ('full-adaptive', 200.0, 'driver')]
    rows = []
    for scenario, rate, hardware in cases:
        for seed in seeds:
            log(f'[xytable] realtime study: {scenario} {rate:g} Hz {hardware} seed {seed} ...')
            try:
                pair = tracking_pair(env, out_dir, rate, 4, scenario, seed, hardware)
            except RuntimeError as exc:          # a run that failed (e.g. a watchdog trip)
                rows.append({'scenario': scenario, 'rate_hz': rate, 'hardware': hardware,
                             'seed': seed, 'ratio': float('inf'), 'error': str(exc)[-300:],
                             'kept_bag': getattr(exc, 'kept', None),
                             'timing': getattr(exc, 'timing', {}),
                             'late_fraction': 0.0, 'missing_fraction': 0.0,
                             'latency_p99_ms': float('nan')})
                continue
            rt = pair['realtime']
            rows.append({'scenario': scenario, 'rate_hz': rate, 'hardware': hardware,
                         'seed': seed, 'ratio': pair['ratio'],
                         'realtime_y_max_mm': rt['last_cycle_y_max_mm'],
                         'lockstep_y_max_mm': pair['lockstep']['last_cycle_y_max_mm'],
                         'late_fraction': rt['late'] / max(rt['samples'], 1),
                         'missing_fraction': rt['missing'] / max(rt['samples'], 1),
                         'overruns': rt['overruns'], 'bridged': rt['bridged'],
                         'held': rt['held'], 'latency_p99_ms': rt['latency_p99_us'] / 1e3,
                         'timing': rt['timing'],
                         'steal_fraction': rt['steal_fraction']})
    shutil.rmtree(out_dir, ignore_errors=True)
    floor.append(wakeup_latency(env, 5000, ('latency0',))['latency0'])
    return {'machine': f'{platform.node()} {platform.machine()}, {os.cpu_count()} cores',
            'date': time.strftime('%Y-%m-%d'), 'cycles': 4, 'rows': rows,
            'wakeup_floor': floor}


# the wake-up measurements: the OS's idling (-1) and the request the realtime runs hold (0)
WAKEUP_SETTINGS = {'default': -1, 'latency0': 0}


def wakeup_latency(env: dict, n: int, keys=tuple(WAKEUP_SETTINGS)) -> dict:
    """A SCHED_FIFO thread sleeping to 1 kHz instants: how late it runs, for each of ``keys``
    (WAKEUP_SETTINGS: without and with the CPU wake-up latency request, --cpu-latency-us)."""
    out = {}
    for key in keys:
        latency = WAKEUP_SETTINGS[key]
        run = subprocess.run([sys.executable, '-m', 'xytable_bringup.wakeup', str(n), '1000',
                              str(latency), '50'], env=env, capture_output=True, text=True,
                             timeout=120, check=True)
        out[key] = json.loads(run.stdout.strip().splitlines()[-1])
    return out


def bench(quick: bool = False, log=print) -> dict:
    """Run every measurement; return the result object."""
    env = dict(os.environ, ROS_DOMAIN_ID=os.environ.get('XYTABLE_BENCH_DOMAIN', '88'),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    out_dir = tempfile.mkdtemp(prefix='xytable-bench-')
    res: dict = {'machine': f'{platform.node()} {platform.machine()}, {os.cpu_count()} cores, '
                            f'Python {platform.python_version()}',
                 'date': time.strftime('%Y-%m-%d')}
    log('[xytable] bench: cores ...')
    res.update(core_costs())
    log('[xytable] bench: ping-pong ...')
    pp = pingpong(env, 2000 if quick else 5000)
    res['pingpong_steps_per_s'] = pp['steps_per_s']
    res['pingpong_rtt_p50_us'] = pp['rtt_p50_us']
    res['pingpong_rtt_p99_us'] = pp['rtt_p99_us']
    log('[xytable] bench: wake-up latency ...')
    wake = wakeup_latency(env, 2000 if quick else 10000)
    for key, w in wake.items():
        for q in ('p50_us', 'p99_us', 'p999_us', 'max_us'):
            res[f'wakeup_{q}_{key}'] = w[q]
    res['wakeup_fifo'] = wake['default']['fifo']
    res['wakeup_latency_request_held'] = wake['latency0']['latency_request']
    _lockstep(res, env, out_dir, pp, quick, log)
    for rate, key in ((200.0, '200hz'), (1000.0, '1khz')):
        log(f'[xytable] bench: realtime {key} against lockstep ...')
        pair = tracking_pair(env, out_dir, rate, 2 if quick else 4, 'full-adaptive', 1)
        res[f'realtime_tracking_ratio_{key}'] = pair['ratio']
        _realtime(res, key, pair['realtime'])
    shutil.rmtree(out_dir, ignore_errors=True)
    return res


def _lockstep(res: dict, env: dict, out_dir: str, pp: dict, quick: bool, log) -> None:
    """Lockstep through the graph, four processes and composed, at 200 Hz and 1 kHz."""
    for rate, key in ((200.0, '200hz'), (1000.0, '1khz')):
        for compose, suffix in ((False, ''), (True, '_composed')):
            log(f'[xytable] bench: lockstep {key}{suffix.replace("_", " ")} ...')
            g = graph_run(env, out_dir, f'lockstep_{key}{suffix}', rate, 1 if quick else 3,
                          'lockstep', compose=compose)
            k = f'{key}{suffix}'
            res[f'lockstep_samples_per_s_{k}'] = g['samples_per_s']
            res[f'lockstep_rtf_{k}'] = g['rtf']
            res[f'lockstep_ratio_{k}'] = g['samples_per_s'] / pp['steps_per_s']
            res[f'lockstep_messages_per_s_{k}'] = g['messages_per_s']
            res[f'lockstep_lost_samples_{k}'] = g['lost_encoder_samples']
            res[f'lockstep_cpu_percent_{k}'] = g['cpu_percent']
            # the whole command, start-up, end and the printed analysis included
            res[f'lockstep_command_rtf_{k}'] = g['samples'] / rate / g['command_s']


def _realtime(res: dict, key: str, g: dict) -> None:
    """The realtime run's counters, timing and recorder figures into the results."""
    res[f'realtime_duration_s_{key}'] = g['wall_s']
    res[f'realtime_late_fraction_{key}'] = g['late'] / max(g['samples'], 1)
    res[f'realtime_missing_fraction_{key}'] = g['missing'] / max(g['samples'], 1)
    for name in ('overruns', 'lateness_p99_us', 'lateness_max_us', 'jitter_p50_us',
                 'jitter_p99_us', 'jitter_max_us', 'latency_over_period', 'cpu_percent',
                 'steal_fraction'):
        res[f'realtime_{name}_{key}'] = g[name]
    res[f'realtime_latency_p50_ms_{key}'] = g['latency_p50_us'] / 1e3
    res[f'realtime_latency_p99_ms_{key}'] = g['latency_p99_us'] / 1e3
    # counters against latencies: instants without an on-time setpoint (instant 0 has none
    # by definition) = setpoints that came after their instant + samples never answered
    not_on_time = g['samples'] - g['on_time']
    res[f'realtime_not_on_time_{key}'] = not_on_time
    unanswered = g['bridged'] + g['stale']
    res[f'realtime_unanswered_{key}'] = unanswered
    res[f'realtime_counter_mismatch_{key}'] = not_on_time - g['latency_over_period'] - unanswered
    res[f'recorder_messages_per_s_{key}'] = g['messages_per_s']
    res[f'recorder_lost_samples_{key}'] = g['lost_encoder_samples']
    if key == '1khz':
        from xytable_analysis.report import analyze
        t0 = time.perf_counter()
        analyze([g['bag']], as_json=True)
        res['analyze_s_60s_1khz'] = (time.perf_counter() - t0) * 60.0 / g['wall_s']
        res['analyze_bag_duration_s'] = g['wall_s']
