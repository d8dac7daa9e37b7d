"""``./xytable reproduce``: the paper's simulation cases through the ROS graph, with a report.

Every case runs as ``./xytable run --compose`` does (lockstep, the rig's nodes composed in one
process, talking over DDS, a bag per run), the fastest path that is bit-identical to the
four-process graph (tested; ``--processes`` uses that graph instead), with several
torque-ripple seeds; independent runs go in parallel, each in its own ROS domain. The report compares the second cycle (as the paper's Figs. 3-7) and states
each claim of Section 4 with the measured figure and a verdict.
"""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
import json
import os
import subprocess
import sys
import time

import numpy as np
from xytable_bringup.experiments.reproduce_report import claims_of, report_md
from xytable_contract.codes import DEFAULT_SAMPLE_RATE_HZ

# case -> (scenario, cycles, label in the paper)
CASES = {
    'pd': ('pd', 2, 'PD (Fig. 7 top)'),
    'coulomb': ('coulomb', 2, 'Coulomb, fixed (Fig. 3 top)'),
    'coulomb-adaptive': ('coulomb-adaptive', 2, 'Coulomb, adaptive (Fig. 3 bottom)'),
    'viscous': ('viscous', 2, 'Coulomb + viscous, fixed (Fig. 4 top)'),
    'viscous-adaptive': ('viscous-adaptive', 2, 'Coulomb + viscous, adaptive (Fig. 4 bottom)'),
    'full': ('full', 2, 'full, fixed (Fig. 5 top)'),
    'full-adaptive': ('full-adaptive', 2, 'full, adaptive (Fig. 5 bottom)'),
    'full-80': ('full-80', 2, 'full from 80 %, fixed (Fig. 6 top)'),
    'full-80-adaptive': ('full-80-adaptive', 2, 'full from 80 %, adaptive (Fig. 6 bottom)'),
    'full-unknown-adaptive': ('full-unknown-adaptive', 6, 'full from 0 %, adaptive (Fig. 7 bottom)'),
}


def _run_case(root: str, out: str, case: str, seed: int, rate: float, cycles: int,
              domain: int, compose: bool = True) -> dict:
    scenario = CASES[case][0]
    bag = os.path.join(out, 'bags', f'{case}_s{seed}')
    cmd = [sys.executable, '-m', 'xytable_bringup.cli', 'run', '--scenario', scenario,
           '--cycles', str(cycles), '--seed', str(seed), '--sample-rate', f'{rate:g}',
           '--bag', bag, '--domain-id', str(domain)] + (['--compose'] if compose else [])
    t0 = time.monotonic()
    proc = subprocess.run(cmd, cwd=root, capture_output=True, text=True, timeout=1800)
    if proc.returncode != 0:
        raise RuntimeError(f'run {case} seed {seed} failed ({proc.returncode}):\n{proc.stderr[-2000:]}')
    return {'case': case, 'seed': seed, 'bag': bag, 'wall_s': time.monotonic() - t0}


def _stats(values: list[float]) -> dict:
    a = np.asarray(values, dtype=float)
    return {'mean': float(a.mean()), 'std': float(a.std(ddof=1)) if len(a) > 1 else 0.0,
            'min': float(a.min()), 'max': float(a.max())}


def reproduce(out: str, seeds: int = 3, rate: float = DEFAULT_SAMPLE_RATE_HZ, quick: bool = False,
              jobs: int | None = None, log=print, compose: bool = True) -> dict:
    """Run every case, analyse, write results.json, report.md and figures into ``out``."""
    from xytable_analysis import plots
    os.makedirs(os.path.join(out, 'figures'), exist_ok=True)
    seeds = 1 if quick else seeds
    # A composed run is one thread, part of its time waiting at start and end: one more run
    # than cores keeps them busy (measured, 2 cores: 3 jobs 41 s, 2 jobs 50 s). The
    # four-process graph needs about 2.5 cores (BENCHMARKS.md): one of its runs per two cores.
    cores = os.cpu_count() or 1
    jobs = jobs or (cores + 1 if compose else max(1, cores // 2))
    plan = [(case, seed, (3 if case == 'full-unknown-adaptive' else 2) if quick else CASES[case][1])
            for case in CASES for seed in range(1, seeds + 1)]
    log(f'[xytable] reproduce: {len(plan)} runs ({len(CASES)} cases x {seeds} seed(s)), '
        f'{jobs} in parallel, {rate:g} Hz, into {out}')
    t0 = time.monotonic()
    results = _run_plan(plan, out, rate, jobs, compose, log)
    wall = time.monotonic() - t0
    per_case, runs_by_case = _per_case(results)
    figures = _figures(out, runs_by_case, plots)
    claims = claims_of(per_case)
    result = {'sample_rate_hz': rate, 'seeds': seeds, 'quick': quick, 'wall_s': wall,
              'graph': 'composed' if compose else 'processes',
              'runs': len(plan), 'jobs': jobs, 'cases': per_case, 'claims': claims,
              'figures': figures}
    with open(os.path.join(out, 'results.json'), 'w', encoding='utf-8') as fh:
        json.dump(result, fh, indent=2)
    with open(os.path.join(out, 'report.md'), 'w', encoding='utf-8') as fh:
        fh.write(report_md(result))
    log(f'[xytable] reproduce: done in {wall:.0f} s; report {os.path.join(out, "report.md")}')
    return result


def _run_plan(plan, out: str, rate: float, jobs: int, compose: bool, log) -> list[dict]:
    """Every (case, seed, cycles) through the graph, ``jobs`` at a time."""
    root = os.environ.get('XYTABLE_ROOT', os.getcwd())
    base_domain = int(os.environ.get('XYTABLE_REPRODUCE_DOMAIN_BASE', '20'))
    results = []
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        futures = [pool.submit(_run_case, root, out, case, seed, rate, cycles,
                               base_domain + (i % 50), compose)
                   for i, (case, seed, cycles) in enumerate(plan)]
        for f in futures:
            r = f.result()
            results.append(r)
            log(f'[xytable]   {r["case"]:<24} seed {r["seed"]}  {r["wall_s"]:5.1f} s')
    return results


def _per_case(results: list[dict]) -> tuple[dict, dict]:
    """Per case: cycle-2 statistics over the seeds (encoder and truth), the mean per cycle,
    the final parameters of seed 1; and the loaded runs."""
    from xytable_analysis.bag_io import load_run
    from xytable_analysis.metrics import cycles_from_encoder, cycles_from_truth
    keys = ('x_max_mm', 'x_rms_mm', 'y_max_mm', 'y_rms_mm')
    per_case: dict[str, dict] = {}
    runs_by_case: dict[str, list] = {}
    for r in results:
        run = load_run(r['bag'])
        runs_by_case.setdefault(r['case'], []).append(
            (r['seed'], run, cycles_from_encoder(run), cycles_from_truth(run)))
    for case, runs in runs_by_case.items():
        entry = {'label': CASES[case][2], 'seeds': [s for s, *_ in runs]}
        for source, idx in (('encoder', 2), ('truth', 3)):
            c2 = [next(c for c in rr[idx] if c['cycle'] == 2) for rr in runs]
            entry[f'cycle2_{source}'] = {k: _stats([c[k] for c in c2]) for k in keys}
        ncyc = min(len(rr[2]) for rr in runs)
        entry['per_cycle_encoder'] = [
            {'cycle': c + 1, **{k: _stats([rr[2][c][k] for rr in runs])['mean'] for k in keys}}
            for c in range(ncyc)]
        final = runs[0][1].parameters[-1].tolist() if len(runs[0][1].parameters) else []
        entry['final_parameters_seed1'] = final
        entry['cycle2_y_max_by_seed'] = {
            source: [next(c for c in rr[idx] if c['cycle'] == 2)['y_max_mm'] for rr in runs]
            for source, idx in (('encoder', 2), ('truth', 3))}
        per_case[case] = entry
    return per_case, runs_by_case


def _figures(out, runs_by_case, plots) -> list[str]:
    figs = []
    fig_dir = os.path.join(out, 'figures')
    for case in CASES:
        runs = runs_by_case.get(case)
        if not runs:
            continue
        seed, run, *_ = runs[0]
        figs.append(os.path.relpath(plots.plot_cycle_error(
            run, os.path.join(fig_dir, f'{case}_cycle2.png'), 2), out))
    for case in ('full-unknown-adaptive', 'full-80-adaptive'):
        if case in runs_by_case:
            figs.append(os.path.relpath(plots.plot_parameters(
                runs_by_case[case][0][1], os.path.join(fig_dir, f'{case}_parameters.png')), out))
    rows = {case: runs_by_case[case][0][2] for case in ('pd', 'full-80-adaptive', 'full-unknown-adaptive')
            if case in runs_by_case}
    figs.append(os.path.relpath(plots.plot_cycle_summary(rows, os.path.join(fig_dir, 'convergence.png')), out))
    return figs
