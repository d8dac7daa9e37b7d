"""``./xytable study``: the adaptation study and the floor's ablation (docs/adaptation/).

Two sweeps (``sweeps/adaptation_study.yaml``: T_a x sample rate x 20 seeds from 0 %;
``sweeps/floor.yaml``: the fixed-nominal floor for the loop's choices) run on Dask through
``./xytable sweep`` (resumable; reused when their results exist), and an ablation of every
contribution to the floor at 200 Hz on the headless cores. The report, its tables and the
chosen default are generated from those numbers; nothing in it is typed by hand.
"""
from __future__ import annotations

import collections
import json
import math
import os

import yaml

import numpy as np

from xytable_bringup.engine.headless import run_headless
from xytable_bringup.graph.scenarios import scenario_overrides
from xytable_bringup.experiments.study_report import DIVERGENCE_MARGIN, figures, markdown
from xytable_contract.codes import DEFAULT_SAMPLE_RATE_HZ

TA_KEY = 'controller.adaptation.convergence_time_s'
GAIN_KEY = 'controller.adaptation.gain'
GAINS = ('diagonal', 'covariance')
FINER = 16                  # "quantization off": a converter / encoder this much finer
PAPER_LOOP = {'kalman.input': 'commanded', 'friction_switch': 'estimate'}


def _sweep_dir(root: str, name: str) -> str:
    return os.path.join(root, 'runs', 'sweeps', name)


def ensure_sweep(root: str, name: str, workers: int | None, log) -> list[dict]:
    """The rows of a sweep of sweeps/<name>.yaml (run it, or finish it, if needed)."""
    import pyarrow.parquet as pq
    from xytable_bringup.experiments.sweep import sweep
    out = _sweep_dir(root, name)
    path = os.path.join(out, 'results.parquet')
    spec = _spec_path(root, name)
    inputs = [spec]
    with open(spec, encoding='utf-8') as fh:          # a named plant's file is an input too
        plant = (yaml.safe_load(fh) or {}).get('plant')
    if plant:
        from xytable_hw_sim.plants import plants_dir
        inputs.append(os.path.join(plants_dir(), f'{plant}.yaml'))
    if not os.path.exists(path) or any(os.path.getmtime(path) < os.path.getmtime(p)
                                       for p in inputs):
        log(f'[xytable] study: sweep {name} into {out}')
        sweep(spec, out, workers=workers, progress=False)
    return pq.read_table(path).to_pylist()


def _spec_path(root: str, name: str) -> str:
    """sweeps/<name>.yaml of this package: the source tree, else the installed share/."""
    path = os.path.join(root, 'src', 'xytable_bringup', 'sweeps', f'{name}.yaml')
    if not os.path.isfile(path):
        from ament_index_python.packages import get_package_share_directory
        path = os.path.join(get_package_share_directory('xytable_bringup'), 'sweeps',
                            f'{name}.yaml')
    return path


def _cal(axis: str, field: str) -> float:
    from xytable_control.settings import default_controller_params
    return float(default_controller_params()[f'calibration.{axis}.{field}'])


def ablation_variants() -> list[tuple[str, str, dict, dict, dict]]:
    """(name, what changes, controller overrides, plant overrides, run options)."""
    converter = {'da_min': -2048 * FINER, 'da_max': 2047 * FINER}    # the same force range
    finer_da = {f'calibration.{a}.da_gain_counts_per_n': _cal(a, 'da_gain_counts_per_n') * FINER
                for a in 'xy'} | converter
    plant_da = {f'{a}.da_gain_counts_per_n': _cal(a, 'da_gain_counts_per_n') * FINER
                for a in 'xy'} | converter
    finer_enc = {f'calibration.{a}.encoder_scale_m_per_count':
                 _cal(a, 'encoder_scale_m_per_count') / FINER for a in 'xy'}
    plant_enc = {f'{a}.encoder_scale_m_per_count': _cal(a, 'encoder_scale_m_per_count') / FINER
                 for a in 'xy'}
    return [
        ('paper loop', "the paper's: the prediction takes the commanded force, the friction "
         "model's direction is the estimated velocity's", PAPER_LOOP, {}, {}),
        ('+ reference switch', 'direction from the reference velocity over the applied interval',
         {'kalman.input': 'commanded', 'friction_switch': 'reference'}, {}, {}),
        ('+ net Kalman input', 'the prediction takes the commanded force less the model friction',
         {'kalman.input': 'net', 'friction_switch': 'estimate'}, {}, {}),
        ('defaults (both)', 'net Kalman input and reference switch: the controller.yaml defaults',
         {}, {}, {}),
        ('defaults, ripple off', 'no torque ripple (the deterministic part of the floor)',
         {}, {}, {'ripple': False}),
        (f'defaults, DA {FINER}x finer', f'a converter {FINER}x finer (same force range)',
         finer_da, plant_da, {}),
        (f'defaults, encoder {FINER}x finer', f'encoders {FINER}x finer', finer_enc, plant_enc, {}),
        ('defaults, Kalman noise / 2', 'process noise 100 instead of 200 m/s^3',
         {'kalman.process_noise': 100.0}, {}, {}),
        ('defaults, Kalman noise x 2', 'process noise 400 m/s^3', {'kalman.process_noise': 400.0},
         {}, {}),
        ('defaults, Kalman cv', 'constant-velocity model (no disturbance state), noise 10 m/s^2',
         {'kalman.model': 'cv', 'kalman.process_noise': 10.0}, {}, {}),
        ('defaults, run-in x 2', 'twice the run-in (the start transient)', {}, {},
         {'trajectory': {'run_in_s': 2.0 * _run_in()}}),
        ('defaults, 500 Hz', 'the one-sample delay and the sampling: 2 ms instead of 5 ms',
         {}, {}, {'rate': 500.0}),
        ('defaults, 1 kHz', '1 ms', {}, {}, {'rate': 1000.0}),
    ]


def _run_in() -> float:
    from xytable_control.settings import default_trajectory_params
    return float(default_trajectory_params()['run_in_s'])


def ablation(seeds: list[int], log=lambda *_: None) -> list[dict]:
    """The fixed-nominal floor (scenario full, cycle 2) for every variant, per seed (truth)."""
    rows = []
    for name, what, ctl, plant, opt in ablation_variants():
        values = []
        for seed in seeds:
            o = dict(scenario_overrides('full'))
            o.update(ctl)
            traj = {'cycles': 4, **opt.get('trajectory', {})}
            r = run_headless(o, traj, seed=seed, ripple=opt.get('ripple', True),
                             sample_rate_hz=opt.get('rate', DEFAULT_SAMPLE_RATE_HZ), plant_overrides=plant,
                             engine='numba')
            values.append(next(c for c in r.cycle_stats(truth=True) if c['cycle'] == 2)['y_max_mm'])
        rows.append({'name': name, 'what': what, 'y_max_mm': values,
                     'mean': float(np.mean(values)), 'max': float(np.max(values))})
        log(f'[xytable] study: {name}: mean {rows[-1]["mean"]:.3f} mm')
    return rows


def adaptation_summary(adapt: list[dict], floor: list[dict]) -> dict:
    """Per adaptation gain, sample rate and T_a: cycle-2 ratios to the same seed's floor,
    divergences, saturation, chatter; the chosen default (gain and T_a)."""
    floor_of = {(r['sample_rate_hz'], r['seed']): r['cycle2_y_max_mm'] for r in floor
                if r['controller.kalman.input'] == 'net'
                and r['controller.friction_switch'] == 'reference'}
    groups = collections.defaultdict(list)
    for r in adapt:
        groups[(r.get(GAIN_KEY, 'diagonal'), float(r['sample_rate_hz']), float(r[TA_KEY]))].append(r)
    table = []
    for (gain, rate, ta), rows in sorted(groups.items(), key=lambda kv: (GAINS.index(kv[0][0]),
                                                                          kv[0][1:])):
        ratios = [r['cycle2_y_max_mm'] / floor_of[(r['sample_rate_hz'], r['seed'])] for r in rows]
        finite = [x for x in ratios if math.isfinite(x)]
        table.append({'gain': gain, 'rate': rate, 'ta': ta, 'seeds': len(rows),
                      'diverged': int(sum(bool(r['diverged']) for r in rows)),
                      'ratio_mean': float(np.mean(finite)) if finite else math.nan,
                      'ratio_max': float(np.max(finite)) if finite else math.nan,
                      'cycle2_max_mm': float(np.max([r['cycle2_y_max_mm'] for r in rows])),
                      'last_max_mm': float(np.max([r['last_y_max_mm'] for r in rows])),
                      'saturated_max': float(np.max([r['saturated_fraction'] for r in rows])),
                      'chatter_max': float(np.max([r['chatter_per_s'] for r in rows]))})
    floors = {}
    for rate in sorted({k[0] for k in floor_of}):
        v = [x for (r, _), x in floor_of.items() if r == rate]
        floors[float(rate)] = {'mean': float(np.mean(v)), 'max': float(np.max(v)), 'n': len(v)}
    unstable, ok = {}, []
    for gain in sorted({t['gain'] for t in table}, key=GAINS.index):
        rows = [t for t in table if t['gain'] == gain]
        unstable[gain] = max((t['ta'] for t in rows if t['rate'] == 200.0 and t['diverged']),
                             default=0.0)
        stable_everywhere = {t['ta'] for t in rows} - {t['ta'] for t in rows if t['diverged']}
        ok += [t for t in rows if t['rate'] == 200.0 and t['ta'] in stable_everywhere
               and t['ta'] >= DIVERGENCE_MARGIN * unstable[gain] and t['saturated_max'] < 0.01]
    # the smallest worst-seed ratio; among those within 5 % of it the best last-cycle error
    best = min(t['ratio_max'] for t in ok)
    chosen = min((t for t in ok if t['ratio_max'] <= 1.05 * best), key=lambda t: t['last_max_mm'])
    return {'table': table, 'floors': floors, 'diverged_at_or_below': unstable,
            'chosen': chosen}


def write_report(out: str, abl: list[dict], summary: dict, seeds: int) -> list[str]:
    """report.md, results.json and the figures in ``out``."""
    os.makedirs(out, exist_ok=True)
    pngs = figures(out, abl, summary)
    with open(os.path.join(out, 'results.json'), 'w', encoding='utf-8') as fh:
        json.dump({'ablation': abl, 'adaptation': summary}, fh, indent=1)
    md = os.path.join(out, 'report.md')
    with open(md, 'w', encoding='utf-8') as fh:
        fh.write(markdown(abl, summary, seeds, [os.path.basename(p) for p in pngs]))
    return [md, os.path.join(out, 'results.json'), *pngs]


def study(root: str, out: str, workers: int | None = None, seeds: int = 20, log=print) -> list[str]:
    """Run (or reuse) the sweeps, the ablation, and write the report."""
    adapt = ensure_sweep(root, 'adaptation_study', workers, log)
    floor = ensure_sweep(root, 'floor', workers, log)
    abl = ablation(list(range(1, seeds + 1)), log)
    return write_report(out, abl, adaptation_summary(adapt, floor), seeds)
