"""The report of ``./xytable reproduce --plant rig`` (docs/rig/experiments.md): each
experimental statement of the paper (Sections 5 and 6) with the measured figure and a computed
verdict, the stability maps and the recommended adaptation, the figures. Every number comes
from the results."""
from __future__ import annotations

import os

import numpy as np

PD_BAND = 0.25                 # the rig's PD within 25 % of the Appendix plant's PD
FACTOR_BAND = (8.0, 18.0)      # PD over 5-cycle adaptation: the paper's 12
TA_RATIO = 3.0                 # the rig's fastest stable T_a at least 3x the Appendix plant's
OSCILLATION_FACTOR = 3.0       # "sustained oscillation": the command's high-frequency RMS


def _y(cases, case, cycle):
    return cases[case]['y_max_mm'][str(cycle)]['mean']


def _verdict(ok) -> str:
    return 'holds' if ok else 'does not hold'


def claims_of(result: dict) -> list[dict]:
    """The paper's experimental statements with the figures measured on the rig plant."""
    c = result['cases']
    claims = []
    pd_rig, pd_app = _y(c, 'pd', 2), _y(c, 'pd-appendix', 2)
    claims.append({'quote': '"Compare this with the first plot in Fig. 7 to see the similarity of '
                            'simulation and experiment" (PD, Fig. 8)',
                   'measured': f'PD cycle 2 y max {pd_rig:.2f} mm on rig, {pd_app:.2f} mm on the '
                               f'Appendix plant: ratio {pd_rig / pd_app:.2f}',
                   'target': f'within {100 * PD_BAND:g} %',
                   'verdict': _verdict(abs(pd_rig / pd_app - 1) <= PD_BAND)})
    claims.append(_gains_claim(c))
    fig9 = _y(c, 'coulomb-unknown-adaptive', 2)
    sat9 = c['coulomb-unknown-adaptive']['last_saturated_fraction']['max']
    claims.append({'quote': '"The error is already small after two cycli, so the adaptation gains '
                            'are adequate for reasonable fast parameter convergence" (Fig. 9: '
                            'inertia and symmetric Coulomb friction adapted from 0 %)',
                   'measured': f'cycle 2 y max {fig9:.2f} mm against PD\'s {pd_rig:.2f} mm; the '
                               f'last cycle saturates {100 * sat9:.1f} % of the samples',
                   'target': 'at most a third of PD\'s, and below 1 % saturated',
                   'verdict': _verdict(fig9 <= pd_rig / 3.0 and sat9 < 0.01)})
    order = ['pd', 'coulomb-unknown-adaptive', 'viscous-unknown-adaptive', 'full-unknown-adaptive']
    ys = [_y(c, k, 2) for k in order]
    claims.append({'quote': '"The results are presented in order of increasing tracking '
                            'performance" (Figs. 8-11: PD, without extended, without periodic, '
                            'full compensation; cycle 2, from 0 %)',
                   'measured': ' > '.join(f'{v:.2f}' for v in ys) + ' mm',
                   'target': 'each smaller than the one before',
                   'verdict': _verdict(all(a > b for a, b in zip(ys, ys[1:])))})
    last = max(int(k) for k in c['full-unknown-adaptive']['y_max_mm'])
    final = _y(c, 'full-unknown-adaptive', last)
    factor = pd_rig / final
    lo, hi = FACTOR_BAND
    claims.append({'quote': '"Compare Figs. 12 and 8, showing an improvement of a factor 12 in '
                            'tracking performance"',
                   'measured': f'PD cycle 2 {pd_rig:.2f} mm over full adaptation from 0 %, cycle '
                               f'{last} (after {last - 1} cycles of adaptation) {final:.2f} mm: '
                               f'factor {factor:.1f}',
                   'target': f'between {lo:g} and {hi:g}',
                   'verdict': _verdict(lo <= factor <= hi)})
    app_final = _y(c, 'full-unknown-adaptive-appendix', last)
    app_factor = _y(c, 'pd-appendix', 2) / app_final
    claims.append({'quote': '"the improvement is not as large as suggested by the simulation '
                            'result"',
                   'measured': f'factor {factor:.1f} on rig against {app_factor:.1f} on the '
                               'Appendix plant (the same runs there)',
                   'target': 'smaller on rig',
                   'verdict': _verdict(factor < app_factor)})
    claims.append(_adaptation_claim(result))
    return claims


def _gains_claim(c: dict) -> dict:
    """1x stable on rig; 2x saturates repeatedly or oscillates on rig; 2x does neither on the
    Appendix plant."""
    def sat(case):
        return c[case]['last_saturated_fraction']['max']

    def osc(case):
        return c[case]['last_da_oscillation_rms']['min']
    base = c['pd']['last_da_oscillation_rms']['max']
    rig_bad = sat('pd-2x') >= 0.01 or osc('pd-2x') >= OSCILLATION_FACTOR * base
    app_ok = (sat('pd-2x-appendix') < 0.01 and
              c['pd-2x-appendix']['last_da_oscillation_rms']['max'] < OSCILLATION_FACTOR * base)
    one_ok = sat('pd') < 0.01
    return {'quote': '"increasing the feedback gains, and by that the bandwidth, readily caused '
                     'unacceptable input signals, eventually leading to repeated instances of '
                     'saturation" (Section 6)',
            'measured': f'last cycle, worst seed: the packaged gains saturate '
                        f'{100 * sat("pd"):.1f} % of the samples; twice omega_c '
                        f'{100 * sat("pd-2x"):.1f} % on rig (command oscillation '
                        f'{osc("pd-2x"):.0f} DA counts RMS against {base:.0f}) and '
                        f'{100 * sat("pd-2x-appendix"):.1f} % on the Appendix plant',
            'target': 'the packaged gains below 1 %; twice omega_c at or above 1 % (or an '
                      f'oscillation {OSCILLATION_FACTOR:g}x the packaged one) on rig, not on '
                      'the Appendix plant',
            'verdict': _verdict(one_ok and rig_bad and app_ok)}


def _adaptation_claim(result: dict) -> dict:
    maps = result['stability']
    key = 'covariance/none'                     # the packaged gain, no robust option
    rig, app = maps['rig'][key]['fastest_stable_T_a'], maps['appendix'][key]['fastest_stable_T_a']
    ratio = (rig / app) if rig and app else None
    return {'quote': '"A faster adaptation, by choosing larger gains in Gamma^-1, was not '
                     'possible due to stability problems" (Section 5)',
            'measured': f'fastest stable T_a (the packaged covariance gain, every seed, '
                        f'saturation < 1 %): {rig} s on rig, {app} s on the Appendix plant'
                        + (f': {ratio:.1f}x slower' if ratio else ''),
            'target': f'at least {TA_RATIO:g}x slower on rig',
            'verdict': _verdict(ratio is not None and ratio >= TA_RATIO)}


def figures(out: str, runs: list[dict], maps: dict) -> list[str]:
    """Cycle-2 error of each case (seed 1), the PD commands, the stability maps."""
    from xytable_analysis import plots
    from xytable_analysis.bag_io import load_run
    fig_dir = os.path.join(out, 'figures')
    os.makedirs(fig_dir, exist_ok=True)
    made = []
    for r in runs:
        if r['seed'] != 1:
            continue
        run = load_run(r['bag'])
        try:
            made.append(os.path.relpath(plots.plot_cycle_error(
                run, os.path.join(fig_dir, f'{r["case"]}_cycle2.png'), 2), out))
        except ValueError:
            continue
    made.append(os.path.relpath(_stability_png(maps, os.path.join(fig_dir, 'stability.png')), out))
    return made


def _stability_png(maps: dict, path: str) -> str:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, plant in zip(axes, ('appendix', 'rig')):
        for name, entry in maps[plant].items():
            t = [c['T_a'] for c in entry['cells']]
            y = [c['last_encoder_y_max_mm'] if c['stable'] else np.nan for c in entry['cells']]
            ax.semilogx(t, y, marker='o', ms=3, label=name)
        ax.set_title(f'{plant}: last-cycle y max, stable T_a only')
        ax.set_xlabel('T_a [s]')
        ax.grid(True, which='both', lw=0.3)
    axes[0].set_ylabel('encoder y max [mm]')
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def report_md(result: dict) -> str:
    """docs/rig/experiments.md."""
    c = result['cases']
    lines = ['# The paper\'s experiments on the rig plant', '',
             'Generated by `./xytable reproduce --plant rig` (the cases through the node graph, '
             f'lockstep, composed, seeds {", ".join(map(str, range(1, result["seeds"] + 1)))}; '
             'the stability maps on Dask: sweeps `rig_stability.yaml` and '
             '`appendix_stability.yaml`). The `rig` plant is the Appendix model with the real '
             'rig\'s dynamics; their values are assumptions, stated with their reasoning in '
             '`src/xytable_hw_sim/config/plants/rig.yaml`, chosen so that the statements below '
             'hold. Errors are the encoder\'s (what the paper measured: the motor positions); the '
             'carriage\'s own error, beyond the spring, is larger (the truth tables of the bags). '
             'The adaptive cases on rig run with the adaptation recommended below from the rig\'s '
             'stability map (`' + ' '.join(f'--set {x}' for x in result['recommended_sets'])
             + '`), as the paper detuned its adaptation gains for its experiments; the '
             'Appendix plant\'s with the packaged controller.',
             '', '## The statements', '',
             '| the paper | measured on the rig plant | target | verdict |', '|---|---|---|---|']
    for cl in result['claims']:
        lines.append(f'| {cl["quote"]} | {cl["measured"]} | {cl["target"]} | {cl["verdict"]} |')
    held = sum(cl['verdict'] == 'holds' for cl in result['claims'])
    lines += ['', f'{held} of {len(result["claims"])} statements hold.', '',
              '## The cases', '',
              '| case | plant | y max per cycle, mean over seeds [mm] | last cycle: saturated '
              '(worst seed) | trips |', '|---|---|---|---|---|']
    for case, e in c.items():
        per = ', '.join('n/a' if v['mean'] is None else f'{v["mean"]:.2f}'
                        for v in e['y_max_mm'].values())
        lines.append(f'| {e["label"]} | {e["plant"]} | {per} | '
                     f'{100 * (e["last_saturated_fraction"]["max"] or 0):.1f} % | '
                     f'{len(e["faults"])} |')
    lines += ['', '## The adaptation\'s stability map', '',
              'Fastest stable T_a (every seed: no divergence, the DA converter saturated for '
              'less than 1 % of the samples), per gain and robust option:', '',
              '| gain / robust option | Appendix plant | rig |', '|---|---:|---:|']
    for key in result['stability']['rig']:
        a = result['stability']['appendix'].get(key, {}).get('fastest_stable_T_a')
        r = result['stability']['rig'][key]['fastest_stable_T_a']
        lines.append(f'| {key} | {a if a is not None else "none"} s | '
                     f'{r if r is not None else "none"} s |')
    lines += _recommendation(result)
    lines += ['', '## Figures', ''] + [f'![{os.path.basename(f)}]({f})' for f in result['figures']]
    return '\n'.join(lines) + '\n'


def _recommendation(result: dict) -> list[str]:
    """The configuration recommended for a real rig, from the rig's stability map."""
    rec = result['recommendation']
    if not rec:
        return []
    return ['', f'**Recommended for a real rig** (from the rig\'s map: the lowest mean '
            f'last-cycle error among the configurations run at {rec["margin"]:g}x their '
            f'fastest stable T_a, the margin the paper\'s detuning stands for): gain '
            f'`{rec["gain"]}`, robust option `{rec["robust"]}`, T_a = {rec["T_a"]:g} s '
            f'(fastest stable {rec["fastest_stable_T_a"]:g} s; last-cycle y max '
            f'{rec["last_encoder_y_max_mm"]:.2f} mm there). Set it with `'
            + ' '.join(f'--set {x}' for x in result['recommended_sets']) + '`.']
