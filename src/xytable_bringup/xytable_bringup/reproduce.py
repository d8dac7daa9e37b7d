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
import math
import os
import subprocess
import sys
import time

import numpy as np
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
    claims = _claims(per_case, runs_by_case)
    result = {'sample_rate_hz': rate, 'seeds': seeds, 'quick': quick, 'wall_s': wall,
              'graph': 'composed' if compose else 'processes',
              'runs': len(plan), 'jobs': jobs, 'cases': per_case, 'claims': claims,
              'figures': figures}
    with open(os.path.join(out, 'results.json'), 'w', encoding='utf-8') as fh:
        json.dump(result, fh, indent=2)
    with open(os.path.join(out, 'report.md'), 'w', encoding='utf-8') as fh:
        fh.write(_report_md(result))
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


def _verdict(ok: bool, partly: bool = False) -> str:
    return 'reproduced' if ok else ('partly reproduced' if partly else 'not reproduced')


def _claims(cases: dict, runs_by_case: dict) -> list[dict]:
    def y2(case, src='encoder'):
        return cases[case][f'cycle2_{src}']['y_max_mm']['mean']

    def x2(case):
        return cases[case]['cycle2_encoder']['x_max_mm']['mean']
    claims = []
    # (1) the 8.5 mm PD estimate: max friction / (Lambda K_v), plus ~4 mm of inertia lag
    lam_kv = (4 * 2 * math.pi) ** 2 * 4.3
    friction_max = 12.5 + 3.5 + 10.0 * 0.2 * 4 * math.pi / 3.5
    est = friction_max / lam_kv * 1e3
    inertia = 4.3 * 0.2 * (4 * math.pi / 3.5) ** 2 / lam_kv * 1e3
    pd = y2('pd')
    claims.append({'claim': 'PD: the error due to the lack of friction compensation is at most '
                            '~8.5 mm in y; acceleration feedforward would remove ~4 mm more',
                   'paper': '8.5 mm (+ ~4 mm inertia)', 'measured': f'{pd:.2f} mm max abs y error, '
                   f'estimate from the model: friction {est:.2f} mm + inertia {inertia:.2f} mm',
                   'verdict': _verdict(est * 0.9 <= pd <= (est + inertia) * 1.1)})
    r = y2('coulomb') / y2('viscous')
    claims.append({'claim': 'viscous compensation halves the error (Fig. 3 -> Fig. 4, fixed)',
                   'paper': 'factor 2', 'measured': f'factor {r:.2f}',
                   'verdict': _verdict(1.5 <= r <= 3.0, r > 1.0)})
    r = y2('viscous') / y2('full')
    claims.append({'claim': 'periodic compensation halves it again (Fig. 4 -> Fig. 5, fixed)',
                   'paper': 'factor 2', 'measured': f'factor {r:.2f}',
                   'verdict': _verdict(1.5 <= r <= 3.0, r > 1.0)})
    r = y2('full-80') / y2('full-80-adaptive')
    claims.append({'claim': 'adaptation from 80 % of the parameters cuts the error by ~4 (Fig. 6)',
                   'paper': 'factor 4', 'measured': f'factor {r:.2f}',
                   'verdict': _verdict(2.5 <= r <= 6.0, r > 1.0)})
    r = y2('pd') / y2('full-unknown-adaptive')
    last = cases['full-unknown-adaptive']['per_cycle_encoder'][-1]
    r_last = cases['pd']['per_cycle_encoder'][-1]['y_max_mm'] / last['y_max_mm']
    claims.append({'claim': 'adaptive extended compensation is an order of magnitude better than PD',
                   'paper': 'factor >= 10 (12 in the experiments)',
                   'measured': f'factor {r:.1f} in cycle 2, {r_last:.1f} PD cycle 2 vs last cycle from 0 %',
                   'verdict': _verdict(r >= 10.0, r >= 5.0)})
    return claims + _shape_claims(cases, y2, x2)


def _shape_claims(cases: dict, y2, x2) -> list[dict]:
    """The claims about the course of the error: convergence from 0 %, y against x, the
    order of the friction terms."""
    claims = []
    conv = cases['full-unknown-adaptive']['per_cycle_encoder']
    target = 2.0 * conv[-1]['y_max_mm']
    first = next((c['cycle'] for c in conv if c['y_max_mm'] <= target), None)
    t_conv = None if first is None else first * 3.5
    claims.append({'claim': 'from unknown parameters the error "converges" within ~7 s (two cycles)',
                   'paper': '~7 s', 'measured': (f'max abs y error within 2x of its final value from '
                                                 f'cycle {first} on, i.e. after {t_conv:.1f} s'
                                                 if first else 'not within the run'),
                   'verdict': _verdict(t_conv is not None and t_conv <= 7.0 + 1e-9,
                                       t_conv is not None and t_conv <= 10.5 + 1e-9)})
    worse = [c for c in cases if y2(c) > x2(c)]
    claims.append({'claim': 'the tracking error in y is larger than in x',
                   'paper': 'y worse than x', 'measured': f'{len(worse)} of {len(cases)} cases',
                   'verdict': _verdict(len(worse) == len(cases), len(worse) > len(cases) // 2)})
    order = ['pd', 'coulomb', 'viscous', 'full']
    ys = [y2(c) for c in order]
    claims.append({'claim': 'each added friction term lowers the error (PD > Coulomb > + viscous > full)',
                   'paper': 'monotone', 'measured': ' > '.join(f'{v:.2f}' for v in ys) + ' mm',
                   'verdict': _verdict(all(a > b for a, b in zip(ys, ys[1:])))})
    return claims


def _default(name: str):
    """A controller default (controller.yaml), for the report's prose."""
    from xytable_control.settings import default_controller_params
    return default_controller_params()[name]


def _convergence_sentence(res: dict) -> str:
    rows = res['cases']['full-unknown-adaptive']['per_cycle_encoder']
    final = rows[-1]['y_max_mm']
    first = next((r['cycle'] for r in rows if r['y_max_mm'] <= 2.0 * final), None)
    if first is None:
        return 'the y error is not within 2x of its final value in any cycle.'
    return (f'the paper reaches a small error after about two cycles; here the y error is within '
            f'2x of its final value from cycle {first} on, and falls from '
            f'{rows[0]["y_max_mm"]:.2f} mm in cycle 1 to {final:.2f} mm in cycle {rows[-1]["cycle"]}.')


def _report_md(res: dict) -> str:
    cases = res['cases']
    lines = ['# Reproduction of the simulation results of de Jager (Figs. 3-7, Section 4)', '',
             f'Generated by `./xytable reproduce{" --quick" if res["quick"] else ""}'
             f' --seeds {res["seeds"]} --sample-rate {res["sample_rate_hz"]:g}` '
             f'({res["runs"]} runs through the ROS 2 node graph, lockstep, '
             f'{"composed in one process" if res.get("graph") == "composed" else "one process per node"}'
             f', {res["jobs"]} in parallel, {res["wall_s"]:.0f} s). Torque ripple on; errors are max and RMS of '
             'q_d(t_k) minus the encoder position over the second cycle, mean ± standard '
             'deviation over the seeds (the emulator truth, in results.json, differs by less '
             'than one encoder count).', '',
             '## Second cycle, per case [mm]', '',
             '| case | x max | x rms | y max | y rms |', '|---|---|---|---|---|']
    for case, e in cases.items():
        c = e['cycle2_encoder']
        cell = lambda k: f'{c[k]["mean"]:.3f} ± {c[k]["std"]:.3f}'  # noqa: E731
        lines.append(f'| {e["label"]} | {cell("x_max_mm")} | {cell("x_rms_mm")} | '
                     f'{cell("y_max_mm")} | {cell("y_rms_mm")} |')
    lines += ['', '## Convergence from unknown parameters (0 %), per cycle [mm]', '',
              '| cycle | x max | x rms | y max | y rms |', '|---|---|---|---|---|']
    for c in cases['full-unknown-adaptive']['per_cycle_encoder']:
        lines.append(f'| {c["cycle"]} | {c["x_max_mm"]:.3f} | {c["x_rms_mm"]:.3f} | '
                     f'{c["y_max_mm"]:.3f} | {c["y_rms_mm"]:.3f} |')
    lines += ['', '## The paper\'s claims', '', '| claim | paper | measured | verdict |',
              '|---|---|---|---|']
    for c in res['claims']:
        lines.append(f'| {c["claim"]} | {c["paper"]} | {c["measured"]} | **{c["verdict"]}** |')
    lines += ['', '## Where and why the emulation differs', '',
              '- The paper does not state its sample rate; we use 200 Hz. The one-sample '
              'computation delay, the Kalman prediction and the Coulomb switching all scale '
              'with it.',
              '- The paper\'s Niemeyer-Slotine gains are not printed; our gains come from the '
              'documented convergence-time rule (controller.py) with T_a = '
              f'{_default("adaptation.convergence_time_s"):g} s, chosen by the adaptation study '
              '(docs/adaptation/report.md). Faster or slower adaptation moves the adaptive rows, '
              'not the fixed ones.',
              '- The loop is not exactly the paper\'s: the Kalman prediction takes '
              f'`kalman.input: {_default("kalman.input")}` and the friction model\'s direction '
              f'comes from `friction_switch: {_default("friction_switch")}` (the paper\'s: '
              '`commanded`, `estimate`). docs/adaptation/report.md measures what each costs; '
              'they lower the fixed and the adaptive rows, which is why the factors of the '
              'periodic and the 80 % claims exceed the paper\'s.',
              '- Kalman filter: the paper gives no model; ours is a constant-acceleration-'
              'disturbance model chosen by measurement (kalman.py).',
              f'- Convergence from 0 %: {_convergence_sentence(res)}', '',
              '## Figures', '']
    for f in res['figures']:
        lines.append(f'![{os.path.basename(f)}]({f})')
    lines.append('')
    return '\n'.join(lines)
