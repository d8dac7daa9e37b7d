"""``./xytable bench``: how fast the rig goes, beside the machine's own limits.

Measures (and prints as a BENCHMARKS.md-ready table):

* cores (:mod:`cores`): per-sample cost of the plant step, the Kalman filter and the
  controller update with each engine, and the headless closed loop in simulated seconds per
  wall second at 1 kHz;
* the machine (:mod:`machine`): the raw rclpy ping-pong between two processes and between two
  nodes of one process (the ceilings of the process graph and of the composed rig), and a
  SCHED_FIFO thread's wake-up latency;
* lockstep: closed-loop samples per second through the full graph (recorder included) at
  200 Hz and 1 kHz, four processes and composed, the real-time factor, and the ratios to the
  ping-pongs measured in the same run (the figures of merit); the controller's handling of a
  sample (take -> setpoint publish, measured in the node) with each engine; the composed
  1 kHz ratios from interleaved rounds (:mod:`composed`);
* realtime, judged as its user judges it: full-adaptive on the wall clock against the same
  run in lockstep (same seed), at 200 Hz, 1 kHz and 2 kHz: the tracking ratio (y max of the
  last cycle, realtime / lockstep), late and missing setpoints, the latency from the sample
  instant t_k to the arrival of setpoint k+1 (p50/p99), checked against the counters: every
  instant without an on-time setpoint is either a setpoint that arrived after its instant
  (latency > Ts) or one the controller never sent (a sample it bridged, or superseded by a
  newer one in a burst: stale); sample-timer jitter, sampling lateness, CPU per node;
* ``--realtime-study``: the same ratio for several scenarios, seeds and the driver path;
* bags: recorder messages per second with no loss; ``analyze`` time of the 60 s 1 kHz bag.

Targets are reported, never asserted.
"""
from __future__ import annotations

import os
import shutil
import tempfile
import time

from xytable_bringup.bench.cores import core_costs
from xytable_bringup.bench.composed import composed_rounds, lockstep_keys
from xytable_bringup.bench.machine import ack_waits, pingpong, provenance, wakeup_latency
from xytable_bringup.bench.runs import graph_run, RunLog, tracking_pair
from xytable_bringup.bench.study_report import STUDY_TARGETS


def realtime_study(seeds=(1, 2, 3), log=print) -> dict:
    """Realtime/lockstep tracking ratio over scenarios, seeds, rates and the driver path.
    Every run gets its row in ``runs`` (failed or faulted ones say why); a case whose pair
    did not complete has its ratio None and the reason."""
    env = dict(os.environ, ROS_DOMAIN_ID=os.environ.get('XYTABLE_BENCH_DOMAIN', '88'),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    # the commit and its cleanliness as the study starts: what it measures
    origin = provenance('./xytable bench --realtime-study'
                        + (f' --seeds {len(seeds)}' if len(seeds) != 3 else ''))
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
    return {**origin, 'cycles': 4, 'rows': rows, 'runs': runs.rows, 'wakeup_floor': floor}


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
    log('[xytable] bench: acknowledgement waits ...')
    res.update(ack_waits(env, 3 if quick else 5))
    log('[xytable] bench: wake-up latency ...')
    wake = wakeup_latency(env, 2000 if quick else 10000)
    for key, w in wake.items():
        for q in ('p50_us', 'p99_us', 'p999_us', 'max_us'):
            res[f'wakeup_{q}_{key}'] = w[q]
    res['wakeup_fifo'] = wake['default']['fifo']
    res['wakeup_latency_request_held'] = wake['latency0']['latency_request']
    # the ping-pong in one process, the composed rig at 1 kHz and the controller's engines,
    # in interleaved rounds (bench/composed.py); then the other lockstep runs
    composed_rounds(res, env, out_dir, pp['steps_per_s'], quick, log, runs)
    _lockstep(res, env, out_dir, pp, quick, log, runs)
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
    """Lockstep through the graph at 200 Hz (four processes and composed) and 1 kHz (four
    processes; composed: bench/composed.py's rounds)."""
    for rate, key, compose in ((200.0, '200hz', False), (200.0, '200hz', True),
                               (1000.0, '1khz', False)):
        suffix = '_composed' if compose else ''
        log(f'[xytable] bench: lockstep {key}{suffix.replace("_", " ")} ...')
        name = f'lockstep_{key}{suffix}'
        g = runs.attempt(name, lambda: graph_run(env, out_dir, name, rate,
                                                 1 if quick else 3, 'lockstep',
                                                 compose=compose))
        if g is not None:
            lockstep_keys(res, f'{key}{suffix}', g, rate, pp['steps_per_s'],
                          res.get('pingpong_inprocess_steps_per_s') if compose else None)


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
