"""Tracking-error statistics of a run, per cycle, in the paper's terms (mm). Pure numpy."""
from __future__ import annotations

import math

import numpy as np

from xytable_analysis.bag_io import RunData
from xytable_contract.codes import REFERENCE_PATH as PHASE_PATH
from xytable_contract.codes import CONTROLLER_OK, ENCODER_FAULT, HARDWARE_COUNTERS

PARAMETER_NAMES = ['theta_1_x_kg', 'theta_2_y_kg'] + [
    f'{axis}_{term}_{sign}' for sign in ('pos', 'neg') for axis in ('x', 'y')
    for term in ('a_c', 'a_v', 'a_p1', 'a_p2')]


# Where a run's time went near a watchdog trip: the longest count of the emulator's watchdog
# (setpoint_silence_max: 1 when every setpoint is on time; a driver does not report it) and the
# controller's longest gap between encoder samples and longest wait of one in its process.
TIMING_KEYS = {'hardware': ('setpoint_silence_max', 'setpoint_silence_max_at'),
               'controller': ('sample_gap_max_us', 'sample_gap_max_at', 'take_delay_max_us',
                              'take_delay_max_at')}


def _cycle_rows(cycle: np.ndarray, phase: np.ndarray, err_m: np.ndarray,
                faulted: dict[int, int], held: np.ndarray | None = None) -> list[dict]:
    """Per path cycle: max/RMS per axis [mm] of the samples that were controlled.

    A cycle in ``faulted`` ({cycle: first uncontrolled sample}, :func:`faulted_cycles`) gets
    no numbers: the table ran at zero current, and a small error there would read as good
    tracking. Samples the controller held at zero output (``held``) are left out and counted.
    """
    rows = []
    on_path = phase == PHASE_PATH
    for c in sorted(set(int(v) for v in cycle[on_path]) | set(faulted)):
        if c in faulted:
            rows.append({'cycle': c, 'faulted': True,
                         'note': f'not under control from sample {faulted[c]} on '
                                 '(hardware fault, or the controller stopped): not evaluated'})
            continue
        sel = on_path & (cycle == c)
        n_held = int(np.count_nonzero(held[sel])) if held is not None else 0
        if n_held:
            sel = sel & ~held
        e = err_m[sel] * 1e3
        e = e[np.all(np.isfinite(e), axis=1)]
        if len(e) == 0:
            continue
        rows.append({'cycle': c, 'samples': int(len(e)), 'held': n_held,
                     'x_max_mm': float(np.max(np.abs(e[:, 0]))),
                     'x_rms_mm': float(math.sqrt(np.mean(e[:, 0] ** 2))),
                     'y_max_mm': float(np.max(np.abs(e[:, 1]))),
                     'y_rms_mm': float(math.sqrt(np.mean(e[:, 1] ** 2)))})
    return rows


def fault_mask(run: RunData, samples: np.ndarray) -> np.ndarray:
    """True where the table was not under control at a sample: the hardware reported a
    latched fault (encoder status FAULT), or the span before it in which the controller had
    stopped commanding (a safety trip, a dead controller: its last state came before the
    hardware's watchdog latched)."""
    if len(run.encoder_sample) == 0 or len(samples) == 0:
        return np.zeros(len(samples), dtype=bool)
    idx = np.clip(np.searchsorted(run.encoder_sample, samples), 0, len(run.encoder_sample) - 1)
    known = run.encoder_sample[idx] == samples
    mask = known & (run.encoder_status[idx] == ENCODER_FAULT)
    faults = run.encoder_sample[run.encoder_status == ENCODER_FAULT]
    if len(faults) and len(run.state_sample):
        first = int(faults.min())
        before = run.state_sample[run.state_sample < first]
        if len(before) and int(before.max()) + 1 < first:
            mask |= (samples > int(before.max())) & (samples < first)
    return mask


def faulted_cycles(run: RunData) -> dict[int, int]:
    """{path cycle: its first sample not under control (:func:`fault_mask`)}, over every
    sample of the reference: the encoder and the truth tables leave out the same cycles."""
    if len(run.ref_sample) == 0:
        return {}
    mask = fault_mask(run, run.ref_sample) & (run.ref_phase == PHASE_PATH)
    out: dict[int, int] = {}
    for c, k in zip(run.ref_cycle[mask], run.ref_sample[mask]):
        out.setdefault(int(c), int(k))
    return out


def cycles_from_encoder(run: RunData) -> list[dict]:
    """Per-cycle max/RMS of q_d(t_k) - encoder position (what a real rig measures) [mm]."""
    held = run.status != CONTROLLER_OK if len(run.status) else None
    return _cycle_rows(run.cycle, run.phase, run.tracking_error, faulted_cycles(run), held)


def truth_error(run: RunData) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(sample, phase, cycle, q_d - true position) where the emulator's truth is recorded."""
    if len(run.truth_sample) == 0 or len(run.ref_sample) == 0:
        return (np.zeros(0, dtype=np.int64),) * 3 + (np.zeros((0, 2)),)
    common, it, ir = np.intersect1d(run.truth_sample, run.ref_sample, return_indices=True)
    err = run.ref_position[ir] - run.truth_position[it]
    return common, run.ref_phase[ir], run.ref_cycle[ir], err


def cycles_from_truth(run: RunData) -> list[dict]:
    """Per-cycle max/RMS of q_d - true position (emulator runs only) [mm]."""
    sample, phase, cycle, err = truth_error(run)
    if len(sample) == 0:
        return []
    return _cycle_rows(cycle, phase, err, faulted_cycles(run))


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
        'hardware': {k: hw.get(k) for k in (*HARDWARE_COUNTERS, 'fault_reason',
                                            *TIMING_KEYS['hardware']) if k in hw},
        'controller': {k: ctl.get(k) for k in ('held', 'missing_reference', 'gaps', 'bridged',
                                               'long_gaps', 'stale', 'backwards', 'resends',
                                               *TIMING_KEYS['controller'])
                       if k in ctl},
        'topics': run.topics,
        'parameter_changes': parameter_changes(run),
    }
    return out


def parameter_changes(run: RunData) -> list[dict]:
    """The parameter changes made during the run, in sample order, each with the cycle and
    phase of the sample it took effect at (None where the controller recorded no state)."""
    out = []
    for ch in sorted(run.parameter_changes, key=lambda c: c['sample']):
        i = np.searchsorted(run.state_sample, ch['sample'])
        found = i < len(run.state_sample) and run.state_sample[i] == ch['sample']
        out.append(dict(ch, cycle=int(run.cycle[i]) if found else None,
                        phase=int(run.phase[i]) if found else None))
    return out


def cycle(rows: list[dict], number: int) -> dict | None:
    """The row of one cycle, or None."""
    return next((r for r in rows if r['cycle'] == number and not r.get('faulted')), None)
