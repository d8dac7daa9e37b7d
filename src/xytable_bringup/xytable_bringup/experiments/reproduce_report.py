"""The report of ``./xytable reproduce`` (every number and verdict from its results): the
paper's claims, where the emulation differs, and the targets beyond the paper."""
from __future__ import annotations

import math
import os


def _verdict(ok: bool, partly: bool = False) -> str:
    return 'reproduced' if ok else ('partly reproduced' if partly else 'not reproduced')


def claims_of(cases: dict) -> list[dict]:
    """Each claim of the paper's Section 4 with the measured figure and a verdict."""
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


Y_COUNT_MM = 0.0162999          # one y encoder count (Table 2's fac) [mm]


def _truth_sentence(cases: dict) -> str:
    """How far the emulator truth's cycle-2 y max (results.json) is from the encoder's, over
    the cases' means, against one encoder count."""
    diffs = [abs(e['cycle2_truth']['y_max_mm']['mean'] - e['cycle2_encoder']['y_max_mm']['mean'])
             for e in cases.values() if 'cycle2_truth' in e]
    if not diffs:
        return 'no emulator truth recorded'
    worst = max(diffs)
    return (f'the emulator truth, in results.json, differs from it by at most {worst * 1e3:.1f} '
            f'um in the cycle-2 y max, {worst / Y_COUNT_MM:.2f} of a y encoder count')


def report_md(res: dict) -> str:
    """The whole report."""
    cases = res['cases']
    lines = ['# Reproduction of the simulation results of de Jager (Figs. 3-7, Section 4)', '',
             f'Generated by `./xytable reproduce{" --quick" if res["quick"] else ""}'
             f' --seeds {res["seeds"]} --sample-rate {res["sample_rate_hz"]:g}` '
             f'({res["runs"]} runs through the ROS 2 node graph, lockstep, '
             f'{"composed in one process" if res.get("graph") == "composed" else "one process per node"}'
             f', {res["jobs"]} in parallel, {res["wall_s"]:.0f} s). Torque ripple on; errors are max and RMS of '
             'q_d(t_k) minus the encoder position over the second cycle, mean ± standard '
             f'deviation over the seeds ({_truth_sentence(cases)}).', '',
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
    lines += _differences_section(res)
    lines += _targets_section(cases) + ['## Figures', '']
    for f in res['figures']:
        lines.append(f'![{os.path.basename(f)}]({f})')
    lines.append('')
    return '\n'.join(lines)


def _differences_section(res: dict) -> list[str]:
    """Where and why the emulation differs from the paper's simulation."""
    return ['', '## Where and why the emulation differs', '',
            '- The paper does not state its sample rate; we use 200 Hz. The one-sample '
            'computation delay, the Kalman prediction and the Coulomb switching all scale '
            'with it.',
            '- The paper\'s Niemeyer-Slotine gains are not printed; our gains come from the '
            'documented convergence-time rule (xytable_control/adaptation.py) with T_a = '
            f'{_default("adaptation.convergence_time_s"):g} s and the '
            f'`{_default("adaptation.gain")}` gain'
            + (' (the rule with the running regressor covariance, so that correlated '
               'parameters converge with T_a too)'
               if _default('adaptation.gain') == 'covariance' else '')
            + ', chosen by the adaptation study (docs/adaptation/report.md). Faster or slower '
            'adaptation moves the adaptive rows, not the fixed ones.',
            '- The loop is not exactly the paper\'s: the Kalman prediction takes '
            f'`kalman.input: {_default("kalman.input")}` and the friction model\'s direction '
            f'comes from `friction_switch: {_default("friction_switch")}` (the paper\'s: '
            '`commanded`, `estimate`). docs/adaptation/report.md measures what each costs; '
            'they lower the fixed and the adaptive rows, which is why the factors of the '
            'periodic and the 80 % claims exceed the paper\'s.',
            '- Kalman filter: the paper gives no model; ours is a constant-acceleration-'
            'disturbance model chosen by measurement (kalman.py).',
            f'- Convergence from 0 %: {_convergence_sentence(res)}', '']


FLOOR_TARGET_MM = 0.35      # issue 17: the fixed-nominal floor, cycle-2 y max at 200 Hz
RATIO_TARGET = 1.5          # issue 17: from 0 %, cycle-2 y max within this factor of the floor


def _targets_section(cases: dict) -> list[str]:
    """Beyond the paper, per seed: the fixed-nominal floor and the convergence from 0 %."""
    if 'full' not in cases or 'full-unknown-adaptive' not in cases:
        return []
    floor, adapt = cases['full'], cases['full-unknown-adaptive']
    lines = ['## Beyond the paper: the floor and one-cycle convergence, per seed', '',
             f'Targets: the fixed-nominal floor (case `full`) at most {FLOOR_TARGET_MM} mm y max '
             f'in cycle 2; from 0 % (`full-unknown-adaptive`) the cycle-2 y max at most '
             f'{RATIO_TARGET}x the same seed\'s floor.', '',
             '| seed | source | floor [mm] | from 0 % [mm] | ratio | floor target | ratio target |',
             '|---:|---|---:|---:|---:|---|---|']
    ok = True
    for source in ('encoder', 'truth'):
        for seed, f, a in zip(floor['seeds'], floor['cycle2_y_max_by_seed'][source],
                              adapt['cycle2_y_max_by_seed'][source]):
            good = (f <= FLOOR_TARGET_MM, a <= RATIO_TARGET * f)
            ok = ok and all(good)
            lines.append(f'| {seed} | {source} | {f:.3f} | {a:.3f} | {a / f:.2f} | '
                         f'{"met" if good[0] else "not met"} | {"met" if good[1] else "not met"} |')
    lines += ['', f'Both targets {"hold" if ok else "do not hold"} for every seed.', '']
    return lines
