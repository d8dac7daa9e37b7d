"""The frequency-response report of ./xytable frf: Bode plots (PNG), the fitted model, the
loop margins of the controller as configured, and, for an emulated table, the comparison with
the plant it was configured with (.md + .yaml). Pure (no ROS)."""
from __future__ import annotations

import math
import os

import matplotlib
matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402

from xytable_analysis.frf import (compare, fit_rigid, fit_two_mass, FrfResult,  # noqa: E402
                                  rigid_response, TwoMass)

MIN_COHERENCE = 0.9
BAND_HZ = (2.0, 40.0)
# the done-when bands of the checks against a configured plant
RIGID_DB, RIGID_DEG = 1.0, 5.0
RESONANCE_REL, DAMPING_REL = 0.03, 0.25


def configured_plant(hw: dict, axis: str) -> dict | None:
    """What the emulator was configured with for an axis (the run's hw_sim parameters), or
    None where the table is not an emulator's (a real board: no truth)."""
    key = f'plant.{axis}.mass_kg'
    if key not in hw:
        return None
    out = {'mass_kg': float(hw[key]),
           'viscous_nspm': 0.5 * (float(hw[f'plant.{axis}.viscous_pos_nspm'])
                                  + float(hw[f'plant.{axis}.viscous_neg_nspm'])),
           'resonance_hz': float(hw.get(f'rig.{axis}.resonance_hz', 0.0)),
           'damping_ratio': float(hw.get(f'rig.{axis}.resonance_damping', 0.0)),
           'motor_fraction': float(hw.get(f'rig.{axis}.motor_mass_fraction', 0.0)),
           'encoder_side': hw.get(f'rig.{axis}.encoder_side', 'motor')}
    return out


def analyse_axis(res: FrfResult, truth: dict | None, controller) -> dict:
    """Fit, checks against the configured plant, and the loop margins of one axis."""
    from xytable_control.linear_loop import controller_response, loop_inertia, margins
    flexible = truth is not None and truth['resonance_hz'] > 0
    rigid = fit_rigid(res, MIN_COHERENCE)
    out = {'axis': res.axis, 'blocks': res.blocks, 'lines': int(len(res.freqs_hz)),
           'coherent_lines': int(np.sum(res.coherence >= MIN_COHERENCE)),
           'rigid_fit': rigid}
    two = None
    if truth is None or flexible:
        two = fit_two_mass(res, MIN_COHERENCE, (truth or {}).get('encoder_side', 'motor'))
        out['two_mass_fit'] = {k: v for k, v in two.items() if k != 'model'}
    if truth is not None:
        out['configured'] = truth
        if flexible:
            out['check'] = {
                'resonance_error': two['resonance_hz'] / truth['resonance_hz'] - 1.0,
                'damping_error': two['damping_ratio'] / truth['damping_ratio'] - 1.0}
            out['check']['verdict'] = ('met' if abs(out['check']['resonance_error']) <= RESONANCE_REL
                                       and abs(out['check']['damping_error']) <= DAMPING_REL
                                       else 'not met')
        else:
            model = rigid_response(truth['mass_kg'], truth['viscous_nspm'], res.sample_period_s,
                                   res.freqs_hz)
            cmp = compare(res, model, MIN_COHERENCE, BAND_HZ)
            cmp['verdict'] = ('met' if cmp['max_db'] is not None and cmp['max_db'] <= RIGID_DB
                              and cmp['max_deg'] <= RIGID_DEG
                              and cmp['lines'] == cmp['lines_in_band'] else 'not met')
            out['check'] = cmp
    axis = 'xy'.index(res.axis)
    out['margins'] = {}
    for label, inertia in (('as configured', None), ('from 0 % (PD)', 0.0)):
        c = controller_response(controller, axis, res.freqs_hz, inertia)
        m = margins(res.freqs_hz, -c * res.response)
        m['inertia'] = loop_inertia(controller, axis)[1] if inertia is None else 'none (PD)'
        out['margins'][label] = m
    return out


def bode_png(res: FrfResult, analysis: dict, out_png: str) -> str:
    """Magnitude, phase and coherence of the measurement, with the fitted and configured models."""
    f = res.freqs_hz
    curves = [('measured', res.response, dict(marker='.', ls='none', ms=4))]
    rig = analysis.get('two_mass_fit')
    if rig:
        m = TwoMass(**{k: rig[k] for k in ('mass_kg', 'motor_fraction', 'resonance_hz',
                                           'damping_ratio', 'viscous_motor_nspm',
                                           'viscous_carriage_nspm', 'actuator_hz')})
        curves.append(('fitted two-mass model', m.response(res.sample_period_s, f), dict(lw=1)))
    rg = analysis['rigid_fit']
    curves.append(('fitted rigid axis', rigid_response(rg['mass_kg'], rg['viscous_nspm'],
                                                        res.sample_period_s, f), dict(lw=0.8, ls='--')))
    truth = analysis.get('configured')
    if truth and not truth['resonance_hz']:
        curves.append(('Table 2 (analytic)', rigid_response(truth['mass_kg'], truth['viscous_nspm'],
                                                            res.sample_period_s, f),
                       dict(lw=1, ls=':')))
    fig, axes = plt.subplots(3, 1, figsize=(7, 7.5), sharex=True,
                             gridspec_kw={'height_ratios': [3, 2, 1]})
    for label, h, style in curves:
        axes[0].semilogx(f, 20 * np.log10(np.abs(h)), label=label, **style)
        axes[1].semilogx(f, np.degrees(np.unwrap(np.angle(h))), label=label, **style)
    axes[2].semilogx(f, res.coherence, '.', ms=4)
    axes[2].axhline(MIN_COHERENCE, lw=0.5, color='k')
    axes[0].set_ylabel('|P| [dB m/N]')
    axes[1].set_ylabel('phase [deg]')
    axes[2].set_ylabel('coherence')
    axes[2].set_xlabel('frequency [Hz]')
    for ax in axes:
        ax.grid(True, which='both', lw=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(f'axis {res.axis}: force at the DA input -> encoder position '
                 f'({res.blocks} periods averaged)')
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    return out_png


def _fmt(v, spec='{:.3g}'):
    return 'n/a' if v is None else spec.format(v)


def markdown(analyses: list[dict], meta: dict, figures: list[str]) -> str:
    """The report, every number from ``analyses``."""
    lines = ['# Frequency response', '',
             f'Generated by `{meta["command"]}` from the bag `{meta["bag"]}` ({meta["hardware"]}, '
             f'plant `{meta["plant"]}`, {meta["clock_mode"]}, {meta["sample_rate_hz"]:g} Hz). '
             'The response P maps the force at the DA input (the DA code / K, held over each '
             'sample) to the encoder position; the zero-order hold is in it and in every model '
             'below; the controller\'s one sample of computation delay is in its C(z) '
             '(xytable_control/linear_loop.py). Closed-loop indirect estimate: process over '
             f'input sensitivity, with the multisine as the instrument. Lines with coherence '
             f'below {MIN_COHERENCE:g} are not used in the fits and the checks.', '']
    for a, fig in zip(analyses, figures):
        rg = a['rigid_fit']
        lines += [f'## Axis {a["axis"]}', '', f'![Bode plot]({os.path.basename(fig)})', '',
                  f'{a["blocks"]} excitation periods averaged; {a["coherent_lines"]} of '
                  f'{a["lines"]} lines with coherence >= {MIN_COHERENCE:g}.', '',
                  f'- Rigid axis fitted: mass {rg["mass_kg"]:.3f} kg, viscous '
                  f'{rg["viscous_nspm"]:.2f} N s/m (RMS log error {rg["rms_log_error"]:.3f}).']
        tm = a.get('two_mass_fit')
        if tm:
            lines.append(f'- Two-mass axis fitted: mass {tm["mass_kg"]:.3f} kg, motor side '
                         f'{tm["motor_fraction"]:.2f} of it, first resonance '
                         f'{tm["resonance_hz"]:.2f} Hz with damping ratio {tm["damping_ratio"]:.3f}, '
                         f'viscous {tm["viscous_motor_nspm"]:.2f} (motor) / '
                         f'{tm["viscous_carriage_nspm"]:.2f} (carriage) N s/m, actuator lag '
                         f'{tm["actuator_hz"]:.0f} Hz (RMS log error {tm["rms_log_error"]:.3f}).')
        check = a.get('check')
        if check and 'max_db' in check:
            lines.append(f'- Against the sampled rigid axis of the configured plant (mass '
                         f'{a["configured"]["mass_kg"]:g} kg, viscous '
                         f'{a["configured"]["viscous_nspm"]:g} N s/m): worst deviation '
                         f'{_fmt(check["max_db"], "{:.2f}")} dB and {_fmt(check["max_deg"], "{:.2f}")}° '
                         f'over {check["lines"]} of the {check["lines_in_band"]} lines in '
                         f'{BAND_HZ[0]:g}-{BAND_HZ[1]:g} Hz with coherence >= {MIN_COHERENCE:g} '
                         f'(target within {RIGID_DB:g} dB and {RIGID_DEG:g}°: {check["verdict"]}).')
        elif check:
            c = a['configured']
            lines.append(f'- Against the configured plant (resonance {c["resonance_hz"]:g} Hz, '
                         f'damping ratio {c["damping_ratio"]:g}): resonance '
                         f'{100 * check["resonance_error"]:+.1f} %, damping ratio '
                         f'{100 * check["damping_error"]:+.1f} % (target within '
                         f'{100 * RESONANCE_REL:g} % and {100 * DAMPING_REL:g} %: {check["verdict"]}).')
        lines += _margins_table(a['margins'])
    return '\n'.join(lines)


def _margins_table(margins: dict) -> list[str]:
    """Per controller: the inertia in its loop, crossover, phase and modulus margins."""
    lines = ['', '| controller | m^ in the loop | crossover | phase margin | modulus margin |',
             '|---|---|---:|---:|---:|']
    for label, m in margins.items():
        lines.append(f'| {label} | {m["inertia"]} | {_fmt(m["crossover_hz"], "{:.2f} Hz")} | '
                     f'{_fmt(m["phase_margin_deg"], "{:.1f}°")} | '
                     f'{_fmt(m["modulus_margin"], "{:.2f}")} at '
                     f'{_fmt(m["modulus_margin_hz"], "{:.1f} Hz")} |')
    return lines + ['']


def write_report(analyses: list[dict], meta: dict, results: list[FrfResult], out_dir: str
                 ) -> list[str]:
    """frf.md, frf.yaml and a Bode plot per axis in ``out_dir``; the paths written."""
    os.makedirs(out_dir, exist_ok=True)
    figures = [bode_png(r, a, os.path.join(out_dir, f'bode_{r.axis}.png'))
               for r, a in zip(results, analyses)]
    md = os.path.join(out_dir, 'frf.md')
    with open(md, 'w', encoding='utf-8') as fh:
        fh.write(markdown(analyses, meta, figures))
    doc = {'meta': meta, 'axes': [_plain(a) for a in analyses],
           'response': {r.axis: {'freqs_hz': r.freqs_hz.tolist(),
                                 'magnitude': np.abs(r.response).tolist(),
                                 'phase_rad': np.angle(r.response).tolist(),
                                 'coherence': r.coherence.tolist()} for r in results}}
    yml = os.path.join(out_dir, 'frf.yaml')
    with open(yml, 'w', encoding='utf-8') as fh:
        yaml.safe_dump(doc, fh, sort_keys=False)
    return [md, yml, *figures]


def _plain(v):
    """numpy and numbers as plain YAML values."""
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, (np.floating, float)):
        return None if not math.isfinite(float(v)) else float(v)
    if isinstance(v, np.integer):
        return int(v)
    return v
