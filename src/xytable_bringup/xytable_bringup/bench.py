"""``./xytable bench``: how fast the rig goes, beside the machine's own limits.

Measures (and prints as a BENCHMARKS.md-ready table):

* cores: per-sample cost of the plant step, the Kalman filter and the controller update (the
  adaptive law is the update minus the two filters), and the headless closed loop (cores only)
  in simulated seconds per wall second at 1 kHz;
* lockstep: closed-loop samples per second through the full graph (recorder included) at
  200 Hz and 1 kHz, the real-time factor, and the ratio to a raw rclpy two-process ping-pong
  measured in the same run (the figure of merit);
* realtime: 60 s at 1 kHz and 20 s at 200 Hz: sample-period jitter, late and missing
  setpoints, encoder-to-setpoint latency, CPU per node;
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
    return {'plant_step_us': plant_us, 'kalman_us': kalman_us, 'controller_update_us': update_us,
            'adaptive_law_us': max(0.0, update_us - kalman_us),
            'headless_rtf_1khz': simulated / r.wall_s}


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
    """Wall time from 'sampling started' to 'finished' in the emulator's log [s]."""
    t_start = t_end = None
    with open(os.path.join(bag, 'xytable', 'emulator.log'), encoding='utf-8') as fh:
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


def graph_run(env: dict, out_dir: str, name: str, rate: float, cycles: int, mode: str) -> dict:
    """One ./xytable run; returns its timing, counters and the bag path."""
    from xytable_analysis.bag_io import load_run
    bag = os.path.join(out_dir, name)
    cmd = [sys.executable, '-m', 'xytable_bringup.cli', 'run', '--cycles', str(cycles),
           '--sample-rate', f'{rate:g}', '--mode', mode, '--bag', bag]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=1800)
    if proc.returncode != 0:
        raise RuntimeError(f'bench run {name} failed:\n{proc.stderr[-2000:]}')
    window = _sampling_window(bag)
    run = load_run(bag)
    hw = run.diagnostics.get('xytable_hw_sim: amplifiers', {})
    with open(os.path.join(bag, 'xytable', 'cpu.yaml'), encoding='utf-8') as fh:
        cpu = yaml.safe_load(fh)
    samples = int(hw.get('sample', len(run.encoder_sample)))
    total_msgs = sum(run.topics.values())
    return {'bag': bag, 'samples': samples, 'wall_s': window, 'samples_per_s': samples / window,
            'rtf': samples / rate / window, 'messages': total_msgs,
            'messages_per_s': total_msgs / window,
            # published samples (every instant but the overruns, which the emulator integrates
            # without publishing) that are not in the bag
            'lost_encoder_samples': samples + 1 - int(hw.get('overruns', 0)) - len(run.encoder_sample),
            'late': int(hw.get('late', 0)), 'missing': int(hw.get('missing', 0)),
            'overruns': int(hw.get('overruns', 0)),
            'jitter_p50_us': float(hw.get('period_jitter_p50_us', 'nan')),
            'jitter_p99_us': float(hw.get('period_jitter_p99_us', 'nan')),
            'jitter_max_us': float(hw.get('period_jitter_max_us', 'nan')),
            'latency_p50_us': float(hw.get('latency_p50_us', 'nan')),
            'latency_p99_us': float(hw.get('latency_p99_us', 'nan')),
            'cpu_s': cpu, 'cpu_percent': {k: 100.0 * v / window for k, v in cpu.items()}}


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
        log(f'[xytable] bench: lockstep {key} ...')
        g = graph_run(env, out_dir, f'lockstep_{key}', rate, 1 if quick else 3, 'lockstep')
        res[f'lockstep_samples_per_s_{key}'] = g['samples_per_s']
        res[f'lockstep_rtf_{key}'] = g['rtf']
        res[f'lockstep_ratio_{key}'] = g['samples_per_s'] / pp['steps_per_s']
        res[f'lockstep_messages_per_s_{key}'] = g['messages_per_s']
        res[f'lockstep_lost_samples_{key}'] = g['lost_encoder_samples']
        res[f'lockstep_cpu_percent_{key}'] = g['cpu_percent']
    for rate, key, cycles in ((200.0, '200hz', 1 if quick else 5), (1000.0, '1khz', 2 if quick else 16)):
        log(f'[xytable] bench: realtime {key} ...')
        g = graph_run(env, out_dir, f'realtime_{key}', rate, cycles, 'realtime')
        res[f'realtime_duration_s_{key}'] = g['wall_s']
        res[f'realtime_late_fraction_{key}'] = g['late'] / max(g['samples'], 1)
        res[f'realtime_missing_fraction_{key}'] = g['missing'] / max(g['samples'], 1)
        res[f'realtime_overruns_{key}'] = g['overruns']
        res[f'realtime_jitter_p50_us_{key}'] = g['jitter_p50_us']
        res[f'realtime_jitter_p99_us_{key}'] = g['jitter_p99_us']
        res[f'realtime_jitter_max_us_{key}'] = g['jitter_max_us']
        res[f'realtime_latency_p50_ms_{key}'] = g['latency_p50_us'] / 1e3
        res[f'realtime_latency_p99_ms_{key}'] = g['latency_p99_us'] / 1e3
        res[f'realtime_cpu_percent_{key}'] = g['cpu_percent']
        res[f'recorder_messages_per_s_{key}'] = g['messages_per_s']
        res[f'recorder_lost_samples_{key}'] = g['lost_encoder_samples']
        if key == '1khz':
            from xytable_analysis.report import analyze
            t0 = time.perf_counter()
            analyze([g['bag']], as_json=True)
            res['analyze_s_60s_1khz'] = time.perf_counter() - t0
            res['analyze_bag_duration_s'] = g['wall_s']
    import shutil
    shutil.rmtree(out_dir, ignore_errors=True)
    return res


def markdown(res: dict) -> str:
    """The BENCHMARKS.md table."""
    def f(key, fmt='{:.1f}'):
        v = res.get(key)
        return 'n/a' if v is None else fmt.format(v)
    cpu = res.get('realtime_cpu_percent_1khz', {})
    rows = [
        ('cores: plant step (both axes)', f('plant_step_us', '{:.1f} µs'), ''),
        ('cores: Kalman correct + predict (both axes)', f('kalman_us', '{:.1f} µs'), ''),
        ('cores: controller update (Kalman + Slotine–Li + adaptation)', f('controller_update_us', '{:.1f} µs'), ''),
        ('cores: adaptive law alone', f('adaptive_law_us', '{:.1f} µs'), ''),
        ('headless closed loop at 1 kHz', f('headless_rtf_1khz', '{:.0f}× real time'), '≥ 100×'),
        ('raw rclpy ping-pong (two processes)', f('pingpong_steps_per_s', '{:.0f} steps/s'),
         f'p50 {f("pingpong_rtt_p50_us", "{:.0f}")} µs, p99 {f("pingpong_rtt_p99_us", "{:.0f}")} µs'),
        ('lockstep graph 200 Hz (recorder included)', f('lockstep_samples_per_s_200hz', '{:.0f} samples/s'),
         f'RTF {f("lockstep_rtf_200hz", "{:.2f}")}, ratio {f("lockstep_ratio_200hz", "{:.2f}")} (target ≥ 0.70)'),
        ('lockstep graph 1 kHz (recorder included)', f('lockstep_samples_per_s_1khz', '{:.0f} samples/s'),
         f'RTF {f("lockstep_rtf_1khz", "{:.2f}")}, ratio {f("lockstep_ratio_1khz", "{:.2f}")} (target ≥ 0.70)'),
        ('realtime 1 kHz: late / missing setpoints',
         f'{100 * res.get("realtime_late_fraction_1khz", 0):.3f} % / {100 * res.get("realtime_missing_fraction_1khz", 0):.3f} %',
         'late < 0.1 %'),
        ('realtime 1 kHz: period jitter p50 / p99 / max',
         f'{f("realtime_jitter_p50_us_1khz", "{:.0f}")} / {f("realtime_jitter_p99_us_1khz", "{:.0f}")} / {f("realtime_jitter_max_us_1khz", "{:.0f}")} µs', ''),
        ('realtime 1 kHz: encoder → setpoint latency p50 / p99',
         f'{f("realtime_latency_p50_ms_1khz", "{:.3f}")} / {f("realtime_latency_p99_ms_1khz", "{:.3f}")} ms', 'p99 < 0.5 ms'),
        ('realtime 1 kHz: CPU per node', ', '.join(f'{k} {v:.0f} %' for k, v in cpu.items()), ''),
        ('realtime 200 Hz: late / p99 latency',
         f'{100 * res.get("realtime_late_fraction_200hz", 0):.3f} % / {f("realtime_latency_p99_ms_200hz", "{:.3f}")} ms', ''),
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
