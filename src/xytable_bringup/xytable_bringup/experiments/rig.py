"""``./xytable reproduce --plant rig``: the paper's experiments (Section 5, Figs. 8-12) on the
rig plant, through the graph, with the adaptation's stability map on both plants, and a report
(docs/rig/experiments.md) that quotes each experimental statement of the paper with its
computed verdict.

The runs go as ``./xytable reproduce`` runs its simulation cases (lockstep, composed, several
seeds in parallel, a bag each). The stability maps are Dask sweeps (``sweeps/rig_stability.yaml``
on the rig, ``appendix_stability.yaml`` on the Appendix plant). A configuration is stable at a
T_a when no seed diverged (any cycle beyond 50 mm) and no seed saturated the DA converter for
1 % of its samples or more, the paper's "unacceptable input signals ... repeated instances of
saturation".
"""
from __future__ import annotations

import json
import math
import os
import time

import numpy as np

from xytable_contract.codes import DEFAULT_SAMPLE_RATE_HZ

# case -> (scenario, cycles, --set items, plant, what it is in the paper). RECOMMENDED: the
# adaptation recommended for a real rig from the rig's stability map, as the paper detuned its
# adaptation gains for its experiments ("the gains had to be detuned to avoid stability
# problems", Section 3.3).
OMEGA_2X = f'controller.omega_c_rad_s={2 * 4 * 2 * math.pi!r}'
RECOMMENDED = 'RECOMMENDED'
CASES = {
    'pd': ('pd', 2, [], 'rig', 'PD (Fig. 8)'),
    'coulomb-unknown-adaptive': ('coulomb-adaptive', 2, ['controller.initial_fraction=0.0',
                                                         RECOMMENDED],
                                 'rig', 'inertia + Coulomb, symmetric, from 0 %, adaptive (Fig. 9)'),
    'viscous-unknown-adaptive': ('viscous-adaptive', 2, ['controller.initial_fraction=0.0',
                                                         RECOMMENDED],
                                 'rig', 'no periodic compensation, from 0 %, adaptive (Fig. 10)'),
    'full-unknown-adaptive': ('full-unknown-adaptive', 6, [RECOMMENDED], 'rig',
                              'full, from 0 %, adaptive (Fig. 11: cycle 2; Fig. 12: cycle 6, after '
                              '5 cycles of adaptation)'),
    'pd-2x': ('pd', 2, [OMEGA_2X], 'rig', 'PD at twice omega_c (the gains the paper could not use)'),
    'pd-appendix': ('pd', 2, [], 'appendix', 'PD on the Appendix plant'),
    'pd-2x-appendix': ('pd', 2, [OMEGA_2X], 'appendix', 'PD at twice omega_c on the Appendix plant'),
    'full-unknown-adaptive-appendix': ('full-unknown-adaptive', 6, [], 'appendix',
                                       'full, from 0 %, adaptive, on the Appendix plant'),
}
STABLE_SATURATION = 0.01     # a stable run saturates fewer samples than this fraction
SWEEPS = ('rig_stability', 'appendix_stability')


def recommended_sets(rec: dict) -> list[str]:
    """The --set items of a recommendation (gain, T_a, robust option)."""
    from xytable_bringup.experiments.sweep_spec import ROBUST_OPTIONS
    items = [f'controller.adaptation.gain={rec["gain"]}',
             f'controller.adaptation.convergence_time_s={rec["T_a"]!r}']
    return items + [f'controller.{k}={str(v).lower() if isinstance(v, bool) else v}'
                    for k, v in ROBUST_OPTIONS[rec['robust']].items()]


def _run_case(root: str, out: str, case: str, seed: int, rate: float, domain: int,
              recommended: list[str]) -> dict:
    import subprocess
    import sys
    scenario, cycles, sets, plant, _label = CASES[case]
    sets = [x for item in sets for x in (recommended if item == RECOMMENDED else [item])]
    bag = os.path.join(out, 'bags', f'{case}_s{seed}')
    cmd = [sys.executable, '-m', 'xytable_bringup.cli', 'run', '--scenario', scenario,
           '--cycles', str(cycles), '--seed', str(seed), '--sample-rate', f'{rate:g}', '--bag',
           bag, '--domain-id', str(domain), '--compose', '--plant', plant]
    for item in sets:
        cmd += ['--set', item]
    t0 = time.monotonic()
    proc = subprocess.run(cmd, cwd=root, capture_output=True, text=True, timeout=1800)
    # a run may trip (a safety limit, the watchdog): its bag still tells what happened
    return {'case': case, 'seed': seed, 'bag': bag, 'wall_s': time.monotonic() - t0,
            'exit': proc.returncode, 'stderr': proc.stderr[-500:]}


def run_metrics(bag: str) -> dict:
    """What the report uses from one run: the encoder's per-cycle errors, the DA converter's
    saturation and the oscillation of the command (per cycle), the trip if any."""
    from xytable_analysis.bag_io import load_run
    from xytable_analysis.metrics import cycles_from_encoder, cycles_from_truth
    from xytable_bringup.graph.results import hardware_fault
    run = load_run(bag)
    enc, tru = cycles_from_encoder(run), cycles_from_truth(run)
    per_cycle = []
    for c in sorted(set(int(v) for v in run.cycle[run.phase == 1])):
        sel = (run.cycle == c) & (run.phase == 1)
        da = run.da_command[sel].astype(float)
        smooth = np.array([np.convolve(da[:, a], np.ones(11) / 11, mode='same') for a in (0, 1)]).T
        per_cycle.append({'cycle': c,
                          'saturated_fraction': float(np.mean(run.saturated[sel].any(axis=1))),
                          'da_oscillation_rms': [float(v) for v in (da - smooth)[5:-5].std(axis=0)]})
    return {'encoder': enc, 'truth': tru, 'control': per_cycle, 'fault': hardware_fault(run)}


def _stats(values) -> dict:
    a = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if not len(a):
        return {'mean': None, 'min': None, 'max': None, 'n': 0}
    return {'mean': float(a.mean()), 'min': float(a.min()), 'max': float(a.max()), 'n': len(a)}


def _cycle_y(m: dict, cycle: int) -> float | None:
    row = next((r for r in m['encoder'] if r['cycle'] == cycle and not r.get('faulted')), None)
    return None if row is None else row['y_max_mm']


def summarise(runs: list[dict]) -> dict:
    """Per case: the encoder's y max per cycle over the seeds, the saturation and the command's
    oscillation of the last cycle, the trips."""
    cases: dict = {}
    for r in runs:
        cases.setdefault(r['case'], []).append(r)
    out = {}
    for case, rs in cases.items():
        ncyc = CASES[case][1]
        out[case] = {
            'label': CASES[case][4], 'plant': CASES[case][3], 'seeds': [r['seed'] for r in rs],
            'y_max_mm': {str(c): _stats([_cycle_y(r['metrics'], c) for r in rs])
                         for c in range(1, ncyc + 1)},      # str keys: as results.json has them
            'last_saturated_fraction': _stats([r['metrics']['control'][-1]['saturated_fraction']
                                               if r['metrics']['control'] else None for r in rs]),
            'last_da_oscillation_rms': _stats([max(r['metrics']['control'][-1]['da_oscillation_rms'])
                                               if r['metrics']['control'] else None for r in rs]),
            'faults': [r['metrics']['fault'] for r in rs if r['metrics']['fault']]}
    return out


def stability_map(rows: list[dict]) -> dict:
    """From a stability sweep's rows: per (gain, robust) and T_a, whether every seed was stable,
    the worst saturated fraction and the mean last-cycle encoder y max; the fastest stable T_a
    (the smallest T_a from which every larger one in the grid is stable too)."""
    groups: dict = {}
    for r in rows:
        key = (r['controller.adaptation.gain'], r['robust'])
        groups.setdefault(key, {}).setdefault(float(r['controller.adaptation.convergence_time_s']),
                                              []).append(r)
    out = {}
    for (gain, robust), by_ta in sorted(groups.items()):
        cells = []
        for ta, rs in sorted(by_ta.items()):
            stable = all(not r['diverged'] and r['saturated_fraction'] < STABLE_SATURATION
                         for r in rs)
            cells.append({'T_a': ta, 'stable': stable, 'seeds': len(rs),
                          'unstable_seeds': sum(1 for r in rs if r['diverged'] or
                                                r['saturated_fraction'] >= STABLE_SATURATION),
                          'worst_saturated_fraction': max(r['saturated_fraction'] for r in rs),
                          'last_encoder_y_max_mm': _stats([r.get('last_encoder_y_max_mm')
                                                           for r in rs])['mean']})
        fastest = None
        for cell in reversed(cells):          # from the slowest: stable all the way down
            if not cell['stable']:
                break
            fastest = cell['T_a']
        out[f'{gain}/{robust}'] = {'gain': gain, 'robust': robust, 'cells': cells,
                                   'fastest_stable_T_a': fastest}
    return out


def recommend(rig_map: dict, margin: float = 2.0) -> dict | None:
    """The gain, robust option and T_a the project recommends for a real rig: among the
    configurations stable at ``margin`` times their fastest stable T_a (the paper detuned its
    gains for stability), the one with the lowest mean last-cycle error there."""
    best = None
    for entry in rig_map.values():
        fastest = entry['fastest_stable_T_a']
        if fastest is None:
            continue
        cells = [c for c in entry['cells'] if c['T_a'] >= margin * fastest - 1e-9 and c['stable']]
        if not cells:
            continue
        cell = cells[0]
        if cell['last_encoder_y_max_mm'] is None:
            continue
        cand = {'gain': entry['gain'], 'robust': entry['robust'], 'T_a': cell['T_a'],
                'fastest_stable_T_a': fastest, 'margin': margin,
                'last_encoder_y_max_mm': cell['last_encoder_y_max_mm']}
        if best is None or cand['last_encoder_y_max_mm'] < best['last_encoder_y_max_mm']:
            best = cand
    return best


def experiments(out: str, seeds: int = 3, rate: float = DEFAULT_SAMPLE_RATE_HZ,
                jobs: int | None = None, workers: int | None = None, log=print) -> dict:
    """Run the cases and the sweeps, write results.json and report.md into ``out``."""
    from concurrent.futures import ThreadPoolExecutor
    from xytable_bringup.experiments.rig_report import claims_of, report_md, figures
    os.makedirs(out, exist_ok=True)
    root = os.environ.get('XYTABLE_ROOT', os.getcwd())
    plan = [(case, seed) for case in CASES for seed in range(1, seeds + 1)]
    jobs = jobs or (os.cpu_count() or 1) + 1
    base = int(os.environ.get('XYTABLE_REPRODUCE_DOMAIN_BASE', '20'))
    t0 = time.monotonic()
    maps = {}
    from xytable_bringup.experiments.study import ensure_sweep
    for name in SWEEPS:            # runs/sweeps/<name>, reused while the spec is unchanged
        rows = ensure_sweep(root, name, workers, log)
        maps[name.split('_')[0]] = stability_map(rows)
        log(f'[xytable]   sweep {name}: {len(rows)} points')
    rec = recommend(maps['rig'])
    if rec is None:
        raise RuntimeError('no configuration of the rig\'s stability map is stable; nothing to '
                           'recommend for the adaptive cases')
    recommended = recommended_sets(rec)
    log(f'[xytable] experiments on rig: {len(plan)} runs, {jobs} in parallel, into {out}; '
        f'adaptive cases with {" ".join(recommended)}')
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        futures = [pool.submit(_run_case, root, out, case, seed, rate, base + i % 50,
                               recommended)
                   for i, (case, seed) in enumerate(plan)]
        runs = []
        for f in futures:
            r = f.result()
            r['metrics'] = run_metrics(r['bag'])
            runs.append(r)
            log(f'[xytable]   {r["case"]:<26} seed {r["seed"]}  {r["wall_s"]:5.1f} s'
                + (f'  (exit {r["exit"]})' if r['exit'] else ''))
    cases = summarise(runs)
    result = {'sample_rate_hz': rate, 'seeds': seeds, 'wall_s': time.monotonic() - t0,
              'cases': cases, 'stability': maps, 'recommendation': rec,
              'recommended_sets': recommended,
              'runs': [{k: v for k, v in r.items() if k != 'metrics'} for r in runs]}
    result['claims'] = claims_of(result)
    result['figures'] = figures(out, runs, maps)
    with open(os.path.join(out, 'results.json'), 'w', encoding='utf-8') as fh:
        json.dump(result, fh, indent=2)
    with open(os.path.join(out, 'report.md'), 'w', encoding='utf-8') as fh:
        fh.write(report_md(result))
    log(f'[xytable] experiments: done in {result["wall_s"]:.0f} s; {os.path.join(out, "report.md")}')
    return result
