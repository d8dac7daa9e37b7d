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
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

from xytable_bringup.bench.runs import graph_run, RunLog, tracking_pair
from xytable_bringup.bench.study_report import STUDY_TARGETS


def _per_call_us(fn, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n * 1e6


def core_costs() -> dict:
    """Per-sample costs of the cores [us] and the headless RTF at 1 kHz."""
    from xytable_bringup.engine.headless import run_headless
    from xytable_control.controller import XYTableController
    from xytable_control.settings import controller_config_from_params, default_controller_params
    from xytable_hw_sim.plant import XYTablePlant
    from xytable_hw_sim.rig_params import RigParams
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
    from xytable_bringup.engine.headless import plant_for as headless_plant
    rig = headless_plant({'plant': 'rig'}, 0.001, True, 1, (0.8, 0.8))    # every effect on
    j = [0]

    def rig_step():
        j[0] += 1
        rig.step(int(800 * np.sin(0.01 * j[0])), int(300 * np.cos(0.013 * j[0])))
    rig_us = _per_call_us(rig_step, 5000)
    rig_200 = headless_plant({'plant': 'rig'}, 0.005, True, 1, (0.8, 0.8))

    def rig_step_200():
        j[0] += 1
        rig_200.step(int(800 * np.sin(0.05 * j[0])), int(300 * np.cos(0.065 * j[0])))
    rig_200_us = _per_call_us(rig_step_200, 2000)
    kalman_us = _per_call_us(kalman, 20000) * 2      # both axes
    update_us = _per_call_us(update, 20000)
    from xytable_control.compiled import CompiledController
    fast = CompiledController(controller_config_from_params(p), (0.8, 0.8))

    def update_compiled():
        fast.update((147833, -22700), (0.8, 0.8), (0.1, -0.1), (0.5, 0.2))
    update_compiled_us = _per_call_us(update_compiled, 20000)
    r = run_headless({}, {'cycles': 2}, sample_rate_hz=1000.0)
    simulated = len(r.cycle) / 1000.0
    t0 = time.perf_counter()
    rj = run_headless({}, {'cycles': 2}, sample_rate_hz=1000.0, engine='numba')
    first_call_s = time.perf_counter() - t0        # numba: compile, or load the cache
    return {'plant_step_us': plant_us, 'plant_step_rig_us_1khz': rig_us,
            'plant_step_rig_us_200hz': rig_200_us,
            'plant_substeps_rig_1khz': rig.substeps, 'plant_substeps_rig_200hz': rig_200.substeps,
            'kalman_us': kalman_us, 'controller_update_us': update_us,
            'controller_update_us_compiled': update_compiled_us,
            'controller_compiled_first_call_s': fast.first_call_s,
            'adaptive_law_us': max(0.0, update_us - kalman_us),
            'headless_rtf_1khz': simulated / rj.wall_s,
            'headless_rtf_1khz_python': simulated / r.wall_s,
            'headless_us_per_sample_1khz': rj.wall_s / len(rj.cycle) * 1e6,
            'headless_numba_first_call_s': first_call_s}


def pingpong(env: dict, n: int = 5000) -> dict:
    """The raw two-process rclpy ping-pong rate with the rig's message types."""
    pong = subprocess.Popen([sys.executable, '-m', 'xytable_bringup.bench.pingpong', 'pong', '120'],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        out = subprocess.run([sys.executable, '-m', 'xytable_bringup.bench.pingpong', 'ping', str(n)],
                             env=env, capture_output=True, text=True, timeout=180)
        return json.loads(out.stdout.strip().splitlines()[-1])
    finally:
        pong.kill()
        pong.wait()


def realtime_study(seeds=(1, 2, 3), log=print) -> dict:
    """Realtime/lockstep tracking ratio over scenarios, seeds, rates and the driver path.
    Every run gets its row in ``runs`` (failed or faulted ones say why); a case whose pair
    did not complete has its ratio None and the reason."""
    env = dict(os.environ, ROS_DOMAIN_ID=os.environ.get('XYTABLE_BENCH_DOMAIN', '88'),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    out_dir = tempfile.mkdtemp(prefix='xytable-rtstudy-')
    runs = RunLog()
    # the host's own floor at the study's start and end: a sleeping SCHED_FIFO thread's
    # lateness at 1 kHz with the wake-up latency request the runs hold (nothing else running)
    floor = [wakeup_latency(env, 5000, ('latency0',))['latency0']]
    rows = []
    for scenario, rate, hardware in STUDY_TARGETS:
        for seed in seeds:
            log(f'[xytable] realtime study: {scenario} {rate:g} Hz {hardware} seed {seed} ...')
            pair = tracking_pair(env, out_dir, rate, 4, scenario, seed, runs, hardware)
            rows.append(study_row(scenario, rate, hardware, seed, pair, runs))
    shutil.rmtree(out_dir, ignore_errors=True)
    floor.append(wakeup_latency(env, 5000, ('latency0',))['latency0'])
    return {**provenance('./xytable bench --realtime-study'
                         + (f' --seeds {len(seeds)}' if len(seeds) != 3 else '')),
            'cycles': 4, 'rows': rows, 'runs': runs.rows, 'wakeup_floor': floor}


def study_row(scenario: str, rate: float, hardware: str, seed: int, pair: dict,
              runs: RunLog) -> dict:
    """One case and seed of the study: the ratio and the realtime run's counters, or why
    there is no ratio (the failed or faulted runs of the pair)."""
    row = {'scenario': scenario, 'rate_hz': rate, 'hardware': hardware, 'seed': seed,
           'ratio': pair['ratio'], 'encoder_stream': pair['encoder_stream']}
    rt = pair['realtime']
    if pair['ratio'] is None:
        names = {f'{m}_{scenario}_{rate:g}hz_s{seed}_{hardware}' for m in ('rt', 'ls')}
        bad = [r for r in runs.failed if r['name'] in names]
        row['error'] = '; '.join(f'{r["name"]} {r["status"]}: {r["why"]}' for r in bad) or \
            'no last cycle to compare'
        row['kept_bag'] = next((r.get('kept_bag') for r in bad if r.get('kept_bag')), None)
        row['timing'] = next((r.get('timing') for r in bad if r.get('timing')), {})
    if rt is not None:
        samples = max(rt['samples'], 1)
        row.update({'realtime_y_max_mm': rt['last_cycle_y_max_mm'],
                    'lockstep_y_max_mm': (pair['lockstep'] or {}).get('last_cycle_y_max_mm'),
                    'late_fraction': rt['late'] / samples,
                    'missing_fraction': rt['missing'] / samples,
                    'overruns': rt['overruns'], 'bridged': rt['bridged'], 'held': rt['held'],
                    'latency_p99_ms': rt['latency_p99_us'] / 1e3, 'timing': rt['timing'],
                    'steal_fraction': rt['steal_fraction']})
    return row


def provenance(command: str) -> dict:
    """Where results come from: the machine, the date, the command and the commit (with
    '+changes' when tracked files differ from it)."""
    from xytable_bringup.graph.run import repo_root
    root = repo_root()

    def git(*args):
        try:
            return subprocess.run(['git', '-C', root, *args], capture_output=True, text=True,
                                  timeout=30).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            return ''
    commit = git('rev-parse', '--short=12', 'HEAD') or 'unknown'
    if git('status', '--porcelain', '--untracked-files=no'):
        commit += '+changes'
    return {'machine': f'{platform.node()} {platform.machine()}, {os.cpu_count()} cores, '
                       f'Python {platform.python_version()}',
            'date': time.strftime('%Y-%m-%d %H:%M'), 'command': command, 'commit': commit}


# the wake-up measurements: the OS's idling (-1) and the request the realtime runs hold (0)
WAKEUP_SETTINGS = {'default': -1, 'latency0': 0}


def wakeup_latency(env: dict, n: int, keys=tuple(WAKEUP_SETTINGS)) -> dict:
    """A SCHED_FIFO thread sleeping to 1 kHz instants: how late it runs, for each of ``keys``
    (WAKEUP_SETTINGS: without and with the CPU wake-up latency request, --cpu-latency-us)."""
    out = {}
    for key in keys:
        latency = WAKEUP_SETTINGS[key]
        run = subprocess.run([sys.executable, '-m', 'xytable_bringup.bench.wakeup', str(n), '1000',
                              str(latency), '50'], env=env, capture_output=True, text=True,
                             timeout=120, check=True)
        out[key] = json.loads(run.stdout.strip().splitlines()[-1])
    return out


def bench(quick: bool = False, log=print) -> dict:
    """Run every measurement; return the result object. A graph run that fails or faults
    gets its row in ``runs`` with why, and its figures are absent; the rest is measured."""
    env = dict(os.environ, ROS_DOMAIN_ID=os.environ.get('XYTABLE_BENCH_DOMAIN', '88'),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    out_dir = tempfile.mkdtemp(prefix='xytable-bench-')
    runs = RunLog()
    res: dict = {**provenance('./xytable bench' + (' --quick' if quick else '')),
                 'runs': runs.rows}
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
    log('[xytable] bench: ping-pong in one process ...')
    res.update(pingpong_inprocess(env, 2000 if quick else 5000))
    _lockstep(res, env, out_dir, pp, quick, log, runs)
    _engines(res, env, out_dir, quick, log, runs)
    for rate, key in ((200.0, '200hz'), (1000.0, '1khz'), (2000.0, '2khz')):
        log(f'[xytable] bench: realtime {key} against lockstep ...')
        pair = tracking_pair(env, out_dir, rate, 2 if quick else 4, 'full-adaptive', 1, runs)
        res[f'realtime_tracking_ratio_{key}'] = pair['ratio']
        res[f'realtime_encoder_stream_{key}'] = pair['encoder_stream']
        if pair['realtime'] is not None:
            _realtime(res, key, pair['realtime'])
    shutil.rmtree(out_dir, ignore_errors=True)
    return res


def _lockstep(res: dict, env: dict, out_dir: str, pp: dict, quick: bool, log,
              runs: RunLog) -> None:
    """Lockstep through the graph, four processes and composed, at 200 Hz and 1 kHz."""
    for rate, key in ((200.0, '200hz'), (1000.0, '1khz')):
        for compose, suffix in ((False, ''), (True, '_composed')):
            log(f'[xytable] bench: lockstep {key}{suffix.replace("_", " ")} ...')
            name = f'lockstep_{key}{suffix}'
            g = runs.attempt(name, lambda: graph_run(env, out_dir, name, rate,
                                                     1 if quick else 3, 'lockstep',
                                                     compose=compose))
            if g is None:
                continue
            k = f'{key}{suffix}'
            res[f'lockstep_samples_per_s_{k}'] = g['samples_per_s']
            res[f'lockstep_rtf_{k}'] = g['rtf']
            res[f'lockstep_ratio_{k}'] = g['samples_per_s'] / pp['steps_per_s']
            if compose:        # read against the ceiling of one process
                res[f'lockstep_inprocess_ratio_{key}{suffix}'] = (
                    g['samples_per_s'] / res['pingpong_inprocess_steps_per_s'])
            res[f'lockstep_handling_p50_us_{k}'] = g['handling_p50_us']
            res[f'lockstep_messages_per_s_{k}'] = g['messages_per_s']
            res[f'lockstep_lost_samples_{k}'] = g['lost_encoder_samples']
            res[f'lockstep_cpu_percent_{k}'] = g['cpu_percent']
            # the whole command, start-up, end and the printed analysis included
            res[f'lockstep_command_rtf_{k}'] = g['samples'] / rate / g['command_s']


def pingpong_inprocess(env: dict, n: int) -> dict:
    """The ping-pong of two nodes in one process, each way rclpy offers it here (bench/
    pingpong.py INPROCESS_WAYS), and the best: the ceiling of the composed rig."""
    from xytable_bringup.bench.pingpong import INPROCESS_WAYS
    out = {}
    for way in INPROCESS_WAYS:
        run = subprocess.run([sys.executable, '-m', 'xytable_bringup.bench.pingpong',
                              'inprocess', str(n), way], env=env, capture_output=True,
                             text=True, timeout=300, check=True)
        out[f'pingpong_inprocess_steps_per_s_{way}'] = json.loads(
            run.stdout.strip().splitlines()[-1])['steps_per_s']
    best = max(INPROCESS_WAYS, key=lambda w: out[f'pingpong_inprocess_steps_per_s_{w}'])
    out['pingpong_inprocess_steps_per_s'] = out[f'pingpong_inprocess_steps_per_s_{best}']
    out['pingpong_inprocess_way'] = best
    return out


def _engines(res: dict, env: dict, out_dir: str, quick: bool, log, runs: RunLog) -> None:
    """The controller's per-sample handling (take -> setpoint publish, measured in the node)
    with each engine, in the composed 1 kHz lockstep run: compiled (the default, the run
    _lockstep made) against python (the reference)."""
    if 'lockstep_handling_p50_us_1khz_composed' not in res:
        return
    log('[xytable] bench: lockstep 1khz composed, engine python ...')
    name = 'lockstep_1khz_composed_python'
    g = runs.attempt(name, lambda: graph_run(env, out_dir, name, 1000.0, 1 if quick else 3,
                                             'lockstep', compose=True,
                                             sets=('controller.engine=python',)))
    if g is None:
        return
    compiled = res['lockstep_handling_p50_us_1khz_composed']
    res['controller_handling_p50_us_compiled'] = compiled
    res['controller_handling_p50_us_python'] = g['handling_p50_us']
    res['controller_handling_ratio'] = compiled / g['handling_p50_us']
    res['lockstep_samples_per_s_1khz_composed_python'] = g['samples_per_s']


def _realtime(res: dict, key: str, g: dict) -> None:
    """The realtime run's counters, timing and recorder figures into the results."""
    res[f'realtime_duration_s_{key}'] = g['wall_s']
    res[f'realtime_late_fraction_{key}'] = g['late'] / max(g['samples'], 1)
    res[f'realtime_missing_fraction_{key}'] = g['missing'] / max(g['samples'], 1)
    res[f'realtime_late_missing_fraction_{key}'] = ((g['late'] + g['missing'])
                                                    / max(g['samples'], 1))
    res[f'realtime_controller_cpu_percent_{key}'] = g['cpu_percent'].get('controller')
    res[f'realtime_handling_p50_us_{key}'] = g['handling_p50_us']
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
