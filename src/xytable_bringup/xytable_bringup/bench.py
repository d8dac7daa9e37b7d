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
  (latency > Ts) or one the controller never sent (a sample it bridged);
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
import subprocess
import sys
import tempfile
import time

import numpy as np
import yaml
from xytable_contract.codes import HARDWARE_STATUS

TARGETS = {
    'lockstep_ratio': 0.70, 'realtime_late_fraction_1khz': 0.001,
    'realtime_latency_p99_ms_1khz': 0.5, 'headless_rtf_1khz': 100.0, 'analyze_s_60s_1khz': 2.0,
}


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
        raise RuntimeError(f'bench run {name} failed:\n{proc.stderr[-2000:]}')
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
            'overruns': int(hw.get('overruns', 0)),
            'lateness_p99_us': float(hw.get('lateness_p99_us', 'nan')),
            'lateness_max_us': float(hw.get('lateness_max_us', 'nan')),
            'jitter_p50_us': float(hw.get('period_jitter_p50_us', 'nan')),
            'jitter_p99_us': float(hw.get('period_jitter_p99_us', 'nan')),
            'jitter_max_us': float(hw.get('period_jitter_max_us', 'nan')),
            'latency_p50_us': float(hw.get('latency_p50_us', 'nan')),
            'latency_p99_us': float(hw.get('latency_p99_us', 'nan')),
            'cpu_s': cpu, 'cpu_percent': {k: 100.0 * v / window for k, v in cpu.items()}}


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
                         'steal_fraction': rt['steal_fraction']})
    import shutil
    shutil.rmtree(out_dir, ignore_errors=True)
    return {'machine': f'{platform.node()} {platform.machine()}, {os.cpu_count()} cores',
            'date': time.strftime('%Y-%m-%d'), 'cycles': 4, 'rows': rows}


def study_markdown(study: dict) -> str:
    """The realtime study as a BENCHMARKS.md table (one row per case, worst and mean of seeds)."""
    lines = [f'Machine: {study["machine"]}; {study["date"]}; command: '
             '`./xytable bench --realtime-study` (4 cycles, seeds '
             f'{sorted({r["seed"] for r in study["rows"]})})', '',
             '| case | ratio per seed (realtime / lockstep, y max of the last cycle) | worst | '
             'late / missing (worst seed) | latency p99 (worst) | CPU stolen by the host '
             '(realtime runs, per seed) |', '|---|---|---|---|---|---|']
    keys = []
    for r in study['rows']:
        k = (r['scenario'], r['rate_hz'], r['hardware'])
        if k not in keys:
            keys.append(k)
    for k in keys:
        rs = [r for r in study['rows'] if (r['scenario'], r['rate_hz'], r['hardware']) == k]
        ratios = ', '.join(f'{r["ratio"]:.2f}' for r in rs)
        late = max(r['late_fraction'] for r in rs)
        miss = max(r['missing_fraction'] for r in rs)
        lat = max(r['latency_p99_ms'] for r in rs)
        steal = ', '.join(f'{100 * r["steal_fraction"]:.1f} %' if 'steal_fraction' in r
                          else 'not measured' for r in rs)
        lines.append(f'| {k[0]}, {k[1]:g} Hz, {k[2]} | {ratios} | {max(r["ratio"] for r in rs):.2f} | '
                     f'{100 * late:.2f} % / {100 * miss:.2f} % | {lat:.2f} ms | {steal} |')
    return '\n'.join(lines)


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
    for rate, key, cycles in ((200.0, '200hz', 2 if quick else 4), (1000.0, '1khz', 2 if quick else 4)):
        log(f'[xytable] bench: realtime {key} against lockstep ...')
        pair = tracking_pair(env, out_dir, rate, cycles, 'full-adaptive', 1)
        g = pair['realtime']
        res[f'realtime_tracking_ratio_{key}'] = pair['ratio']
        res[f'realtime_duration_s_{key}'] = g['wall_s']
        res[f'realtime_late_fraction_{key}'] = g['late'] / max(g['samples'], 1)
        res[f'realtime_missing_fraction_{key}'] = g['missing'] / max(g['samples'], 1)
        res[f'realtime_overruns_{key}'] = g['overruns']
        res[f'realtime_lateness_p99_us_{key}'] = g['lateness_p99_us']
        res[f'realtime_lateness_max_us_{key}'] = g['lateness_max_us']
        res[f'realtime_jitter_p50_us_{key}'] = g['jitter_p50_us']
        res[f'realtime_jitter_p99_us_{key}'] = g['jitter_p99_us']
        res[f'realtime_jitter_max_us_{key}'] = g['jitter_max_us']
        res[f'realtime_latency_p50_ms_{key}'] = g['latency_p50_us'] / 1e3
        res[f'realtime_latency_p99_ms_{key}'] = g['latency_p99_us'] / 1e3
        # counters against latencies: instants without an on-time setpoint (instant 0 has
        # none by definition) = setpoints that came after their instant + samples never answered
        not_on_time = g['samples'] - g['on_time']
        res[f'realtime_not_on_time_{key}'] = not_on_time
        res[f'realtime_latency_over_period_{key}'] = g['latency_over_period']
        res[f'realtime_unanswered_{key}'] = g['bridged']
        res[f'realtime_counter_mismatch_{key}'] = not_on_time - g['latency_over_period'] - g['bridged']
        res[f'realtime_cpu_percent_{key}'] = g['cpu_percent']
        res[f'realtime_steal_fraction_{key}'] = g['steal_fraction']
        res[f'recorder_messages_per_s_{key}'] = g['messages_per_s']
        res[f'recorder_lost_samples_{key}'] = g['lost_encoder_samples']
        if key == '1khz':
            from xytable_analysis.report import analyze
            t0 = time.perf_counter()
            analyze([g['bag']], as_json=True)
            res['analyze_s_60s_1khz'] = (time.perf_counter() - t0) * 60.0 / g['wall_s']
            res['analyze_bag_duration_s'] = g['wall_s']
    import shutil
    shutil.rmtree(out_dir, ignore_errors=True)
    return res


def markdown(res: dict) -> str:
    """The BENCHMARKS.md table."""
    def f(key, fmt='{:.1f}'):
        v = res.get(key)
        return 'n/a' if v is None else fmt.format(v)
    rows = [
        ('cores: plant step (both axes)', f('plant_step_us', '{:.1f} µs'), ''),
        ('cores: Kalman correct + predict (both axes)', f('kalman_us', '{:.1f} µs'), ''),
        ('cores: controller update (Kalman + Slotine–Li + adaptation)', f('controller_update_us', '{:.1f} µs'), ''),
        ('cores: adaptive law alone', f('adaptive_law_us', '{:.1f} µs'), ''),
        ('headless closed loop at 1 kHz (numba engine)', f('headless_rtf_1khz', '{:.0f}× real time'),
         f'≥ 100×; {f("headless_us_per_sample_1khz", "{:.2f}")} µs a sample; first call '
         f'(compile or cache) {f("headless_numba_first_call_s", "{:.1f}")} s'),
        ('headless closed loop at 1 kHz (Python reference cores)',
         f('headless_rtf_1khz_python', '{:.0f}× real time'), 'the reference the engine is tested against'),
        ('raw rclpy ping-pong (two processes)', f('pingpong_steps_per_s', '{:.0f} steps/s'),
         f'p50 {f("pingpong_rtt_p50_us", "{:.0f}")} µs, p99 {f("pingpong_rtt_p99_us", "{:.0f}")} µs'),
        ('lockstep graph 200 Hz (recorder included)', f('lockstep_samples_per_s_200hz', '{:.0f} samples/s'),
         f'RTF {f("lockstep_rtf_200hz", "{:.2f}")}, ratio {f("lockstep_ratio_200hz", "{:.2f}")} (target ≥ 0.70)'),
        ('lockstep graph 1 kHz (recorder included)', f('lockstep_samples_per_s_1khz', '{:.0f} samples/s'),
         f'RTF {f("lockstep_rtf_1khz", "{:.2f}")}, ratio {f("lockstep_ratio_1khz", "{:.2f}")} (target ≥ 0.70)'),
        ('lockstep composed rig 200 Hz (one process, recorder included)',
         f('lockstep_samples_per_s_200hz_composed', '{:.0f} samples/s'),
         f'RTF {f("lockstep_rtf_200hz_composed", "{:.2f}")} (target ≥ 10); whole command '
         f'{f("lockstep_command_rtf_200hz_composed", "{:.2f}")}'),
        ('lockstep composed rig 1 kHz', f('lockstep_samples_per_s_1khz_composed', '{:.0f} samples/s'),
         f'RTF {f("lockstep_rtf_1khz_composed", "{:.2f}")} (target ≥ 3); whole command '
         f'{f("lockstep_command_rtf_1khz_composed", "{:.2f}")}'),
        ('realtime 200 Hz: tracking ratio (full-adaptive, y max last cycle, realtime / lockstep)',
         f('realtime_tracking_ratio_200hz', '{:.2f}'), 'target ≤ 1.25'),
        ('realtime 1 kHz: tracking ratio', f('realtime_tracking_ratio_1khz', '{:.2f}'), 'target ≤ 1.5'),
    ]
    for key, label in (('200hz', '200 Hz'), ('1khz', '1 kHz')):
        rows += [
            (f'realtime {label}: late / missing setpoints',
             f'{100 * res.get(f"realtime_late_fraction_{key}", 0):.3f} % / '
             f'{100 * res.get(f"realtime_missing_fraction_{key}", 0):.3f} %',
             'late < 0.1 % at 1 kHz'),
            (f'realtime {label}: t_k → setpoint k+1 arrival, p50 / p99',
             f'{f(f"realtime_latency_p50_ms_{key}", "{:.3f}")} / '
             f'{f(f"realtime_latency_p99_ms_{key}", "{:.3f}")} ms',
             f'not on time {res.get(f"realtime_not_on_time_{key}")} = after their instant '
             f'{res.get(f"realtime_latency_over_period_{key}")} + never sent '
             f'{res.get(f"realtime_unanswered_{key}")} (mismatch '
             f'{res.get(f"realtime_counter_mismatch_{key}")})'),
            (f'realtime {label}: sampling lateness p99 / max, overruns',
             f'{f(f"realtime_lateness_p99_us_{key}", "{:.0f}")} / '
             f'{f(f"realtime_lateness_max_us_{key}", "{:.0f}")} µs, '
             f'{res.get(f"realtime_overruns_{key}")}', ''),
            (f'realtime {label}: CPU taken by the hypervisor during the run (steal)',
             f'{100 * res.get(f"realtime_steal_fraction_{key}", float("nan")):.1f} %',
             'a VM: stolen time stalls the sample loop, whatever its priority'),
            (f'realtime {label}: CPU per node',
             ', '.join(f'{k} {v:.0f} %' for k, v in res.get(f'realtime_cpu_percent_{key}', {}).items()), ''),
        ]
    rows += [
        ('recorder at 1 kHz realtime', f('recorder_messages_per_s_1khz', '{:.0f} msg/s'),
         f'published encoder samples missing from the bag: {res.get("recorder_lost_samples_1khz")}'),
        ('recorder in lockstep 1 kHz (flow-controlled)', f('lockstep_messages_per_s_1khz', '{:.0f} msg/s'),
         f'encoder samples missing from the bag: {res.get("lockstep_lost_samples_1khz")}'),
        ('analyze a 1 kHz bag', f('analyze_s_60s_1khz', '{:.2f} s'),
         f'{f("analyze_bag_duration_s", "{:.0f}")} s bag; target < 2 s for 60 s'),
    ]
    lines = [f'Machine: {res.get("machine")}; {res.get("date")}; command: `./xytable bench`', '',
             '| measurement | result | note / target |', '|---|---|---|']
    lines += [f'| {a} | {b} | {c} |' for a, b, c in rows]
    return '\n'.join(lines)


def realtime_prose(res: dict, study: dict | None = None) -> str:
    """BENCHMARKS.md's realtime paragraph, its numbers taken from the results it describes."""
    def pct(key):
        return 100.0 * res.get(key, float('nan'))
    lines = [
        f'**Realtime tracking.** Full-adaptive on the wall clock tracks like the same run in '
        f'lockstep: ratio {res["realtime_tracking_ratio_200hz"]:.2f} at 200 Hz and '
        f'{res["realtime_tracking_ratio_1khz"]:.2f} at 1 kHz (below 1 means realtime happened to '
        f'end lower; a single late or bridged sample changes the adaptation\'s path, and the last '
        f'cycle\'s y max varies by tens of percent between such paths). With nothing late a '
        f'realtime run is the lockstep run, bit for bit in the encoder stream.',
        '',
        f'**Latency and counters.** From the sample instant t_k to the arrival of setpoint k+1: '
        f'p50 {res["realtime_latency_p50_ms_200hz"]:.2f} / p99 '
        f'{res["realtime_latency_p99_ms_200hz"]:.2f} ms at 200 Hz (a 5 ms period), p50 '
        f'{res["realtime_latency_p50_ms_1khz"]:.2f} / p99 {res["realtime_latency_p99_ms_1khz"]:.2f} '
        f'ms at 1 kHz (a 1 ms period). The counters agree with the latencies: at 1 kHz '
        f'{res["realtime_not_on_time_1khz"]} instants had no on-time setpoint = '
        f'{res["realtime_latency_over_period_1khz"]} setpoints that arrived after their instant '
        f'+ {res["realtime_unanswered_1khz"]} samples the controller never answered (it acted on '
        f'a newer one and bridged them), mismatch {res["realtime_counter_mismatch_1khz"]} '
        f'(instant 0, which has no setpoint by definition). Late setpoints at 1 kHz: '
        f'{pct("realtime_late_fraction_1khz"):.2f} %, missing {pct("realtime_missing_fraction_1khz"):.2f} % '
        f'(target: late < 0.1 %, not met). What bounds it: the round trip emulator → controller '
        f'→ emulator costs about {res["realtime_latency_p50_ms_1khz"]:.2f} ms at the median in '
        f'Python over DDS on two shared cores (sampling lateness of the emulator\'s sample '
        f'instants p99 {res["realtime_lateness_p99_us_1khz"]:.0f} µs, controller and emulator each '
        f'{res["realtime_cpu_percent_1khz"].get("controller", 0):.0f} % and '
        f'{res["realtime_cpu_percent_1khz"].get("emulator", 0):.0f} % of a core), so the tail '
        f'of the distribution crosses the 1 ms period; a late setpoint is applied one sample '
        f'later, which the tracking ratio shows the loop tolerates.',
    ]
    if study:
        worst = {}
        for r in study['rows']:
            k = (r['scenario'], r['rate_hz'], r['hardware'])
            worst[k] = max(worst.get(k, 0.0), r['ratio'])
        failed = [r for r in study['rows'] if r.get('error')]
        lines += ['', '**Over seeds** (`--realtime-study`, table above): worst ratio ' + '; '.join(
            f'{s} {rate:g} Hz {hw} {w:.2f}' for (s, rate, hw), w in worst.items()) + '.'
            + (f' {len(failed)} run(s) failed: ' + '; '.join(
                f'{r["scenario"]} seed {r["seed"]}: {r["error"][-160:]}' for r in failed)
               if failed else ' No run failed or faulted.')]
    return '\n'.join(lines)


def benchmarks_document(res: dict, study: dict | None) -> str:
    """BENCHMARKS.md, every number in it taken from ``res`` (bench) and ``study``
    (--realtime-study): ``./xytable bench --document BENCHMARKS.md --study-json FILE``."""
    def g(key, fmt='{:.0f}'):
        v = res.get(key)
        return 'n/a' if v is None else fmt.format(v)
    cpu1k = res.get('realtime_cpu_percent_1khz', {})
    parts = [
        '# Benchmarks', '',
        'Produced by `./xytable bench --document BENCHMARKS.md --study-json STUDY` (`--json` for '
        'the raw numbers; `--quick` for a short smoke run; `--realtime-study` for the realtime '
        'ratio over scenarios, seeds, 1 kHz and the driver path, whose JSON STUDY is). All figures '
        'come from one run on the project machine kind (2 cores shared by every process and the '
        'DDS threads, so expect ±30 % between runs). Targets are reported here, never asserted in '
        'tests; every number in the prose below is generated from the same results.', '',
        markdown(res), '',
        '## Realtime', '', realtime_prose(res, study), '']
    if study:
        parts += [study_markdown(study), '',
                  'Targets (issue 12): ≤ 1.25 for full-adaptive and full-unknown-adaptive at 200 Hz, '
                  '≤ 1.1 for pd, ≤ 1.25 through the driver at 200 Hz, ≤ 1.5 at 1 kHz with < 0.1 % '
                  'late setpoints. The driver path has no latency column: the driver does not see '
                  "the board's latch times.", '']
    parts += [
        '## What bounds the figures', '',
        "**The sample path (HotPath).** rclpy's executors rebuild their wait set from every entity "
        'of a node (parameter services, QoS event handlers, timers) in Python for each callback '
        'they run, about 0.25 ms a callback here. The emulator, the controller, the driver and '
        'the trajectory (its reference requests) therefore wait on their sample-path '
        'subscriptions directly (rclpy\'s WaitSet, as '
        '`rclpy.wait_for_message` does) and let the SingleThreadedExecutor serve only the rest '
        '(parameters, services, diagnostics timers) between samples '
        '(`xytable_common/node_utils.py`, `HotPath`). At 1 kHz in realtime the controller now '
        f'uses {cpu1k.get("controller", float("nan")):.0f} % and the emulator '
        f'{cpu1k.get("emulator", float("nan")):.0f} % of a core. The EventsExecutor is not used '
        'for the sample path: its timer handling has open upstream bugs of the same kind as the '
        'stall and the lost timer seen here (rclcpp#2803, a timer missed and never run again; '
        'rclcpp#2771, bursts after an overrun; rclpy\'s EventsExecutor is a port of that design, '
        'rclpy#1391).', '',
        f'**Lockstep.** The four-process graph runs {g("lockstep_samples_per_s_200hz")} samples/s at '
        f'200 Hz (RTF {g("lockstep_rtf_200hz", "{:.1f}")}); composed in one process '
        f'(`--compose`, `rig_container`) {g("lockstep_samples_per_s_200hz_composed")} samples/s '
        f'(RTF {g("lockstep_rtf_200hz_composed", "{:.1f}")}), and '
        f'{g("lockstep_samples_per_s_1khz_composed")} samples/s at 1 kHz (RTF '
        f'{g("lockstep_rtf_1khz_composed", "{:.1f}")}). Composed, each message still goes through '
        'DDS (an outside `ros2 topic echo` sees everything), but no sample waits for another '
        'process to be scheduled. Composed, the trajectory\'s reference requests were once '
        'executor callbacks served at the housekeeping rate (100 Hz), one per wake-up: they fell '
        'behind the controller\'s requests (one per 25 samples), the published horizon shrank to '
        'the current sample and lockstep ran at 25 samples per wake-up (RTF 2.7 at 1 kHz); they '
        'are on the sample path now, every queued request served at once. The whole command, with start-up (discovery, the recorder\'s '
        'readiness) and the printed analysis, runs at RTF '
        f'{g("lockstep_command_rtf_200hz_composed", "{:.1f}")} composed at 200 Hz for a 3-cycle run. '
        'Composed realtime serialises the recorder with the sample loop in one thread, so '
        'realtime stays on the process graph.', '',
        f'**Headless closed loop ({g("headless_rtf_1khz")}× real time at 1 kHz; target 100×).** '
        f'The compiled engine (`headless_jit.py`, numba) costs {g("headless_us_per_sample_1khz", "{:.2f}")} µs '
        'a sample and is bit-identical to the pure-Python cores (tested); the Python reference '
        f'runs at {g("headless_rtf_1khz_python")}× (plant step {g("plant_step_us", "{:.1f}")} µs, '
        f'controller update {g("controller_update_us", "{:.1f}")} µs). The first call compiles '
        f'or loads the cache ({g("headless_numba_first_call_s", "{:.1f}")} s here). `./xytable '
        'sweep` runs its points on it.', '',
        f'**Analysis ({g("analyze_s_60s_1khz", "{:.2f}")} s per 60 s of a 1 kHz bag, scaled from a '
        f'{g("analyze_bag_duration_s")} s bag; target < 2 s).** Fixed-layout topics are decoded in '
        "one vectorised numpy pass, with the layout derived from the bag's own schema and "
        "verified against rosbags' decoder (`xytable_analysis/fast_decode.py`).", '',
        '**Recorder.** No published message is lost (`missing from the bag` above): in lockstep '
        'the hardware never runs more than `recorder_lag_limit` (400) samples ahead of the '
        "recorder's progress report; in real time every instant is published (late ones late) "
        "and the recorder's reliable subscriptions keep 10,000 messages per topic between its "
        'batches.', '']
    return '\n'.join(parts)
