"""Tracking-error statistics of a run, per cycle, in the paper's terms (mm). Pure numpy."""
from __future__ import annotations

import math

import numpy as np

from xytable_analysis.bag_io import PHASE_PATH, RunData

PARAMETER_NAMES = ['theta_1_x_kg', 'theta_2_y_kg'] + [
    f'{axis}_{term}_{sign}' for sign in ('pos', 'neg') for axis in ('x', 'y')
    for term in ('a_c', 'a_v', 'a_p1', 'a_p2')]


def _cycle_rows(cycle: np.ndarray, phase: np.ndarray, err_m: np.ndarray) -> list[dict]:
    rows = []
    on_path = phase == PHASE_PATH
    for c in sorted(set(int(v) for v in cycle[on_path])):
        sel = on_path & (cycle == c)
        e = err_m[sel] * 1e3
        e = e[np.all(np.isfinite(e), axis=1)]
        if len(e) == 0:
            continue
        rows.append({'cycle': c, 'samples': int(len(e)),
                     'x_max_mm': float(np.max(np.abs(e[:, 0]))),
                     'x_rms_mm': float(math.sqrt(np.mean(e[:, 0] ** 2))),
                     'y_max_mm': float(np.max(np.abs(e[:, 1]))),
                     'y_rms_mm': float(math.sqrt(np.mean(e[:, 1] ** 2)))})
    return rows


def cycles_from_encoder(run: RunData) -> list[dict]:
    """Per-cycle max/RMS of q_d(t_k) - encoder position (what a real rig measures) [mm]."""
    return _cycle_rows(run.cycle, run.phase, run.tracking_error)


def truth_error(run: RunData) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(sample, phase, cycle, q_d - true position) where the emulator's truth is recorded."""
    if len(run.truth_sample) == 0 or len(run.ref_sample) == 0:
        return (np.zeros(0, dtype=np.int64),) * 3 + (np.zeros((0, 2)),)
    common, it, ir = np.intersect1d(run.truth_sample, run.ref_sample, return_indices=True)
    err = run.ref_position[ir] - run.truth_position[it]
    return common, run.ref_phase[ir], run.ref_cycle[ir], err


def cycles_from_truth(run: RunData) -> list[dict]:
    """Per-cycle max/RMS of q_d - true position (emulator runs only) [mm]."""
    _, phase, cycle, err = truth_error(run)
    return _cycle_rows(cycle, phase, err)


def summary(run: RunData) -> dict:
    """Everything ``./xytable analyze`` reports for one bag (JSON-serialisable)."""
    hw = next((v for k, v in run.diagnostics.items() if k.startswith('xytable_hw')), {})
    ctl = run.diagnostics.get('xytable_controller', {})
    sat = run.saturated.sum(axis=0) if len(run.saturated) else np.zeros(2)
    force_rms = (np.sqrt(np.mean(run.force ** 2, axis=0)) if len(run.force) else np.zeros(2))
    final = run.parameters[-1].tolist() if len(run.parameters) else []
    samples = np.concatenate([run.encoder_sample]) if len(run.encoder_sample) else np.zeros(0)
    gaps = int(np.sum(np.diff(samples) > 1)) if len(samples) > 1 else 0
    out = {
        'bag': run.path,
        'scenario': run.info.get('scenario'),
        'seed': run.info.get('seed'),
        'clock_mode': run.info.get('clock_mode'),
        'sample_rate_hz': (1.0 / run.sample_period_s) if run.sample_period_s else None,
        'samples': int(len(run.encoder_sample)),
        'encoder_gaps': gaps,
        'cycles': cycles_from_encoder(run),
        'cycles_truth': cycles_from_truth(run),
        'force_rms_n': [float(v) for v in force_rms],
        'saturated_samples': [int(v) for v in sat],
        'final_parameters': dict(zip(PARAMETER_NAMES, final)),
        'hardware': {k: hw.get(k) for k in ('late', 'missing', 'saturated', 'rejected',
                                             'overruns', 'faults', 'fault_reason') if k in hw},
        'controller': {k: ctl.get(k) for k in ('held', 'missing_reference', 'jumps',
                                               'backwards', 'resends') if k in ctl},
        'topics': run.topics,
    }
    return out


def cycle(rows: list[dict], number: int) -> dict | None:
    """The row of one cycle, or None."""
    return next((r for r in rows if r['cycle'] == number), None)
