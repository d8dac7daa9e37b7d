"""An identification bag -> the controller's nominal model (YAML with 95 % intervals), a
markdown report, the force-velocity plot and the residual's periodogram."""
from __future__ import annotations

from dataclasses import dataclass, field
import math
import os

import numpy as np
import yaml
from xytable_contract.codes import CONTROLLER_MODE_IDENTIFY as MODE_IDENTIFY, IDENTIFY_NODE

from xytable_analysis.bag_io import BagError, load_run
from xytable_analysis.identify import AxisFit, fit_axis, FitOptions, NOMINAL_KEYS

UNITS = {'mass_kg': 'kg', 'coulomb_pos_n': 'N', 'coulomb_neg_n': 'N', 'viscous_pos_nspm': 'N s/m',
         'viscous_neg_nspm': 'N s/m', 'periodic_pos_n': 'N', 'periodic_neg_n': 'N',
         'periodic_freq_radpm': 'rad/m', 'periodic_phase_pos_rad': 'rad',
         'periodic_phase_neg_rad': 'rad'}


@dataclass
class IdentResult:
    """Per identified axis its fit; where it came from."""

    bag: str
    info: dict
    fits: dict = field(default_factory=dict)       # 'x' / 'y' -> AxisFit

    def table(self) -> str:
        """The identified values with their 95 % intervals, one row per parameter."""
        axes = list(self.fits)
        head = f'{"parameter":<24}' + ''.join(f'{a + " (95 %)":>26}' for a in axes) + '  unit'
        rows = [f'identified from {self.bag}:', head]
        for key in NOMINAL_KEYS:
            cells = ''.join(f'{self.fits[a].values[key]:>14.4f} ± {self.fits[a].ci95[key]:<9.4f}'
                            for a in axes)
            rows.append(f'{key:<24}{cells}  {UNITS[key]}')
        return '\n'.join(rows)


def _axis_arrays(run, axis: int, cal: dict):
    """Positions at the sample instants and the force over each interval (NaN: unknown)."""
    if not len(run.encoder_sample):
        raise BagError(f'{run.path}: no encoder samples')
    n = int(run.encoder_sample.max()) + 1
    q = np.full(n, np.nan)
    q[run.encoder_sample] = cal['encoder_offset_m'] + cal['encoder_scale_m_per_count'] * \
        run.encoder_counts[:, axis]
    F = np.full(n, np.nan)
    phase = np.zeros(n, dtype=np.int64)
    k = run.state_sample
    ok = (run.mode == MODE_IDENTIFY) & (k + 1 < n)
    # the setpoint answering encoder sample k is applied over [t_(k+1), t_(k+2))
    F[k[ok] + 1] = run.da_command[ok, axis] / cal['da_gain_counts_per_n']
    phase[k[ok]] = run.phase[ok]
    return q, F, phase


def identify_bag(bag: str, options: FitOptions | None = None) -> IdentResult:
    """Fit every axis the experiment in ``bag`` identified."""
    run = load_run(bag)
    params = (run.info.get('parameters') or {}).get(IDENTIFY_NODE)
    if not params or not np.any(run.mode == MODE_IDENTIFY):
        raise BagError(f'{bag}: not an identification run (no {IDENTIFY_NODE} parameters or '
                       'identification states); record one with ./xytable identify')
    axes = ['x', 'y'] if params['axes'] == 'both' else [params['axes']]
    result = IdentResult(bag, dict(run.info))
    dt = run.sample_period_s or 1.0 / float(params['sample_rate_hz'])
    for name in axes:
        i = 'xy'.index(name)
        cal = {f: float(params[f'calibration.{name}.{f}']) for f in
               ('encoder_offset_m', 'encoder_scale_m_per_count', 'da_gain_counts_per_n')}
        q, F, phase = _axis_arrays(run, i, cal)
        try:
            result.fits[name] = fit_axis(q, F, dt, phase, options)
        except ValueError as exc:
            raise BagError(f'{bag}: axis {name}: {exc}') from None
    return result


def _yaml(result: IdentResult) -> str:
    nominal = {a: {k: float(f.values[k]) for k in NOMINAL_KEYS} for a, f in result.fits.items()}
    ci = {a: {k: float(f.ci95[k]) for k in NOMINAL_KEYS} for a, f in result.fits.items()}
    info = {k: result.info.get(k) for k in ('seed', 'clock_mode', 'sample_rate_hz', 'hardware',
                                            'axes', 'sets')}
    head = ('# Friction and inertia identified by ./xytable identify (xytable_analysis.identify).\n'
            '# nominal: the controller\'s nominal model (./xytable run --nominal FILE); ci95: the\n'
            '# half-widths of the 95 % intervals. Phases are in (-pi, pi] (the model uses them\n'
            '# only through sin and cos).\n')
    body = {'nominal': nominal, 'ci95': ci,
            'identification': {'bag': result.bag, **info,
                               'windows': {a: f.windows for a, f in result.fits.items()}}}
    return head + yaml.safe_dump(body, sort_keys=False)


def _plots(result: IdentResult, stem: str) -> list[str]:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    axes = list(result.fits)
    fig, ax = plt.subplots(1, len(axes), figsize=(5.5 * len(axes), 4), squeeze=False)
    for a, name in zip(ax[0], axes):
        f = result.fits[name]
        for d, color in ((1.0, 'C0'), (-1.0, 'C3')):
            p = f.pairs[d]
            a.plot(p[:, 0], p[:, 1], 'o', color=color, ms=4,
                   label=f'{"+" if d > 0 else "-"} steady state')
            key = 'pos' if d > 0 else 'neg'
            vmax = float(np.abs(p[:, 0]).max()) if len(p) else 1.0
            v = np.linspace(0, d * vmax, 20)
            a.plot(v, d * f.values[f'coulomb_{key}_n'] + f.values[f'viscous_{key}_nspm'] * v,
                   '-', color=color, lw=1, label=f'fit {key}')
        a.axhline(0, color='k', lw=0.5)
        a.axvline(0, color='k', lw=0.5)
        a.set_xlabel('steady-state velocity [m/s]')
        a.set_ylabel('mean force [N]')
        a.set_title(f'{name}: force-velocity (Coulomb + viscous)')
        a.legend(fontsize=7)
    fv = _save(fig, stem + '_force_velocity.png')
    fig, ax = plt.subplots(len(axes), 1, figsize=(7, 2.8 * len(axes)), squeeze=False)
    for a, name in zip(ax[:, 0], axes):
        f = result.fits[name]
        grid, power = f.periodogram
        a.plot(2 * math.pi / grid * 1e3, power, lw=0.8)
        a.axvline(2 * math.pi / f.values['periodic_freq_radpm'] * 1e3, color='C3', lw=0.8,
                  ls='--', label=f'w_p = {f.values["periodic_freq_radpm"]:.2f} rad/m')
        a.set_xscale('log')
        a.set_xlabel('spatial period [mm]')
        a.set_ylabel('residual reduction [-]')
        a.set_title(f'{name}: periodogram of the position-dependent residual')
        a.legend(fontsize=7)
    return [fv, _save(fig, stem + '_periodogram.png')]


def _table(fits: dict, keys, cell) -> list[str]:
    """A markdown table: one row per key, value and 95 % half-width per axis (``cell``)."""
    rows = ['| parameter | ' + ' | '.join(f'{a} | 95 % ±' for a in fits) + ' | unit |',
            '|---|' + '---:|---:|' * len(fits) + '---|']
    for key in keys:
        rows.append(f'| {key} | ' + ' | '.join('{:.4f} | {:.4f}'.format(*cell(f, key))
                                             for f in fits.values()) + f' | {UNITS[key]} |')
    return rows


def _save(fig, path: str) -> str:
    import matplotlib.pyplot as plt
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_outputs(result: IdentResult, out: str) -> list[str]:
    """FILE (YAML), its report (stem.md) and the two figures; the paths written."""
    os.makedirs(os.path.dirname(os.path.abspath(out)) or '.', exist_ok=True)
    with open(out, 'w', encoding='utf-8') as fh:
        fh.write(_yaml(result))
    stem = os.path.splitext(out)[0]
    pngs = _plots(result, stem)
    md = stem + '.md'
    lines = ['# Friction identification', '',
             f'Bag `{result.bag}`; {result.info.get("hardware")}, {result.info.get("clock_mode")}, '
             f'{result.info.get("sample_rate_hz")} Hz, seed {result.info.get("seed")}; the '
             f'experiment took {result.info.get("total_samples")} samples '
             f'({float(result.info.get("total_samples") or 0) / float(result.info.get("sample_rate_hz") or 1):.1f} s of rig time). '
             'Method: `xytable_analysis/identify.py`: every value from the window fit of the '
             'equation of motion (steady-state cruises, accelerations and constant-DA strokes '
             'together); the intervals count the noise only (no bias of the model structure).',
             '']
    fits = result.fits
    lines += _table(fits, NOMINAL_KEYS, lambda f, k: (f.values[k], f.ci95[k]))
    lines += ['', 'The paper\'s view, a line through the steady-state force-velocity pairs of '
              'the cruises alone (the figure), as a check:', '']
    lines += _table(fits, ('coulomb_pos_n', 'coulomb_neg_n', 'viscous_pos_nspm', 'viscous_neg_nspm'),
                    lambda f, k: f.steady[k])
    lines += ['', f'Windows used: ' + ', '.join(f'{a}: {f.windows}' for a, f in result.fits.items())
              + '; residual RMS: ' + ', '.join(f'{a}: {f.residual_rms_n:.2f} N'
                                              for a, f in result.fits.items()), '',
              f'![force-velocity]({os.path.basename(pngs[0])})', '',
              f'![periodogram]({os.path.basename(pngs[1])})', '']
    with open(md, 'w', encoding='utf-8') as fh:
        fh.write('\n'.join(lines))
    return [out, md, *pngs]
