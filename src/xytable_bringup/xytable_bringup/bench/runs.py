"""The bench's graph runs: one ``./xytable run`` each, measured from its bag, and the record of
every run a bench invocation made (:class:`RunLog`): a run that fails or faults gets its row,
saying why and where its time went, and the bench goes on with the rest."""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import time

import yaml
from xytable_contract.codes import HARDWARE_STATUS

from xytable_bringup.graph.hardware_kinds import DEFAULT as DEFAULT_HARDWARE, HARDWARE_LABEL

_LOG_T = re.compile(r'\[(\d+\.\d+)\]')


class RunFailed(RuntimeError):
    """A bench run that exited non-zero: its output's tail, where its bag was kept, and the
    timing its diagnostics had recorded (run_timing)."""

    def __init__(self, name: str, stderr: str, kept: str | None, timing: dict) -> None:
        super().__init__(f'bench run {name} failed (bag kept: {kept or "none"}):\n'
                         f'{stderr[-2000:]}')
        self.stderr, self.kept, self.timing = stderr, kept, timing


def error_line(error: str) -> str:
    """The line of a failed run's output that says why (the last '[xytable]' line)."""
    lines = [ln.strip() for ln in error.splitlines() if ln.strip()]
    said = [ln for ln in lines if ln.startswith('[xytable]')]
    return (said or lines or ['?'])[-1][:300]


class RunLog:
    """Every graph run of one bench invocation: name, status (ok | faulted | failed), why."""

    def __init__(self) -> None:
        self.rows: list[dict] = []

    def attempt(self, name: str, fn):
        """``fn()``'s result, or None when the run failed (recorded with why)."""
        try:
            out = fn()
        except RunFailed as exc:
            self.rows.append({'name': name, 'status': 'failed', 'why': error_line(exc.stderr),
                              'kept_bag': exc.kept, 'timing': exc.timing})
            return None
        except (RuntimeError, OSError, subprocess.SubprocessError) as exc:
            self.rows.append({'name': name, 'status': 'failed', 'why': str(exc)[-300:],
                              'kept_bag': None, 'timing': {}})
            return None
        status = 'faulted' if isinstance(out, dict) and out.get('faulted') else 'ok'
        self.rows.append({'name': name, 'status': status,
                          'why': out.get('fault', '') if status == 'faulted' else ''})
        return out

    @property
    def failed(self) -> list[dict]:
        return [r for r in self.rows if r['status'] != 'ok']


def _sampling_window(bag: str) -> float:
    """Wall time from 'sampling started' to 'finished' in the hardware's log [s] (the rig's
    log when composed)."""
    t_start = t_end = None
    log = os.path.join(bag, 'xytable', f'{HARDWARE_LABEL}.log')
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
              scenario: str | None = None, seed: int = 1, hardware: str = DEFAULT_HARDWARE,
              compose: bool = False, sets: tuple = ()) -> dict:
    """One ./xytable run (``sets``: its --set NODE.PARAM=VALUE); its timing, counters,
    tracking and bag path (RunFailed if it exited non-zero)."""
    from xytable_analysis.bag_io import load_run
    from xytable_analysis.metrics import cycles_from_truth, cycles_from_encoder
    from xytable_bringup.graph.results import hardware_fault
    bag = os.path.join(out_dir, name)
    cmd = [sys.executable, '-m', 'xytable_bringup.cli', 'run', '--cycles', str(cycles),
           '--sample-rate', f'{rate:g}', '--mode', mode, '--bag', bag, '--seed', str(seed),
           '--hardware', hardware] + (['--scenario', scenario] if scenario else []) + (
               ['--compose'] if compose else []) + [a for kv in sets for a in ('--set', kv)]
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
        cpu_doc = yaml.safe_load(fh)
    cpu, sampling = cpu_doc['lifetime_s'], cpu_doc.get('sampling')
    samples = int(hw.get('sample', len(run.encoder_sample)))
    total_msgs = sum(run.topics.values())
    rows = cycles_from_truth(run) or cycles_from_encoder(run)
    return {**_counters(hw, ctl), 'bag': bag, 'samples': samples, 'wall_s': window,
            'samples_per_s': samples / window,
            'rtf': samples / rate / window, 'messages': total_msgs, 'command_s': command_s,
            # the hypervisor's share of the run (all cores x command_s is what there was)
            'steal_fraction': stolen / ((os.cpu_count() or 1) * command_s),
            'messages_per_s': total_msgs / window,
            # every instant 0..samples is published: those not in the bag are lost
            'lost_encoder_samples': samples + 1 - len(run.encoder_sample),
            'encoder_counts': run.encoder_counts, 'encoder_sample': run.encoder_sample,
            'last_cycle_y_max_mm': (rows[-1].get('y_max_mm') if rows else None),
            'faulted': any(r.get('faulted') for r in rows), 'fault': hardware_fault(run),
            'timing': run_timing(hw, ctl),
            'cpu_s': cpu, 'cpu_percent': cpu_percent(cpu, sampling, window)}


def cpu_percent(lifetime_s: dict, sampling: dict | None, window_s: float) -> dict:
    """Each node's CPU [% of a core] while the hardware sampled (cpu.yaml's 'sampling',
    nodes.sampling_cpu); without that window, its lifetime CPU over the bag's sampling
    window (start-up and teardown included: an upper bound)."""
    if sampling and sampling['wall_s'] > 0.0:
        return {k: 100.0 * v / sampling['wall_s'] for k, v in sampling['cpu_s'].items()}
    return {k: 100.0 * v / window_s for k, v in lifetime_s.items()}


def _counters(hw: dict, ctl: dict) -> dict:
    """A run's counters and timing from the final /diagnostics of its hardware and its
    controller."""
    return {'late': int(hw.get('late', 0)), 'missing': int(hw.get('missing', 0)),
            'on_time': int(hw.get('on_time', 0)),
            'latency_over_period': int(hw.get('latency_over_period', 0)),
            'bridged': int(ctl.get('bridged', 0)), 'held': int(ctl.get('held', 0)),
            'stale': int(ctl.get('stale', 0)),
            # the controller's take -> setpoint publish, per sample (handling.py) [us]
            'handling_p50_us': float(ctl.get('handling_p50_us', 'nan')),
            'handling_p99_us': float(ctl.get('handling_p99_us', 'nan')),
            'update_p50_us': float(ctl.get('update_p50_us', 'nan')),    # its core's part
            'overruns': int(hw.get('overruns', 0)),
            'lateness_p99_us': float(hw.get('lateness_p99_us', 'nan')),
            'lateness_max_us': float(hw.get('lateness_max_us', 'nan')),
            'jitter_p50_us': float(hw.get('period_jitter_p50_us', 'nan')),
            'jitter_p99_us': float(hw.get('period_jitter_p99_us', 'nan')),
            'jitter_max_us': float(hw.get('period_jitter_max_us', 'nan')),
            'latency_p50_us': float(hw.get('latency_p50_us', 'nan')),
            'latency_p99_us': float(hw.get('latency_p99_us', 'nan'))}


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
    from xytable_bringup.graph.run import repo_root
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
                  runs: RunLog, hardware: str = DEFAULT_HARDWARE) -> dict:
    """The same run in realtime and in lockstep: the ratio of their last-cycle y max (None
    unless both ran and neither faulted), and whether their encoder streams are the same."""
    import numpy as np
    name = f'{scenario}_{rate:g}hz_s{seed}_{hardware}'
    rt = runs.attempt(f'rt_{name}', lambda: graph_run(
        env, out_dir, f'rt_{name}', rate, cycles, 'realtime', scenario, seed, hardware))
    ls = runs.attempt(f'ls_{name}', lambda: graph_run(
        env, out_dir, f'ls_{name}', rate, cycles, 'lockstep', scenario, seed, hardware))
    ok = (rt is not None and ls is not None and not rt['faulted'] and not ls['faulted']
          and rt['last_cycle_y_max_mm'] and ls['last_cycle_y_max_mm'])
    same = None
    if rt is not None and ls is not None:
        n = min(len(rt['encoder_counts']), len(ls['encoder_counts']))
        differ = np.nonzero(np.any(rt['encoder_counts'][:n] != ls['encoder_counts'][:n], axis=1))[0]
        same = {'samples': int(n), 'identical': bool(len(differ) == 0 and
                                                     len(rt['encoder_counts']) == len(ls['encoder_counts'])),
                'first_difference': int(rt['encoder_sample'][differ[0]]) if len(differ) else None}
    return {'realtime': rt, 'lockstep': ls, 'encoder_stream': same,
            'ratio': rt['last_cycle_y_max_mm'] / ls['last_cycle_y_max_mm'] if ok else None}
