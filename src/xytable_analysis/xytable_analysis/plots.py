"""PNG figures in the manner of the paper's Figs. 3-12 (matplotlib, Agg backend)."""
from __future__ import annotations

import os

import matplotlib
matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from xytable_analysis.bag_io import RunData
from xytable_contract.codes import REFERENCE_PATH as PHASE_PATH
from xytable_analysis.metrics import PARAMETER_NAMES, truth_error  # noqa: E402


def _label(run: RunData) -> str:
    return str(run.info.get('scenario') or os.path.basename(os.path.normpath(run.path)))


def plot_cycle_error(run: RunData, out_png: str, cycle: int = 2) -> str:
    """Tracking error in x and y over one cycle (encoder and, if present, truth) [mm]."""
    fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    sel = (run.phase == PHASE_PATH) & (run.cycle == cycle)
    if not np.any(sel):
        plt.close(fig)
        raise ValueError(f'{run.path}: no samples of cycle {cycle}')
    t = run.state_time_s[sel] - run.state_time_s[sel][0]
    s_tr, ph, cy, err = truth_error(run)
    tsel = (ph == PHASE_PATH) & (cy == cycle)
    for i, (ax, name) in enumerate(zip(axes, ('x', 'y'))):
        ax.plot(t, run.tracking_error[sel, i] * 1e3, lw=0.8, label='encoder')
        if np.any(tsel):
            tt = (s_tr[tsel] - s_tr[tsel][0]) * (run.sample_period_s or 1.0)
            ax.plot(tt, err[tsel, i] * 1e3, lw=0.8, alpha=0.8, label='true (emulator)')
        ax.set_ylabel(f'{name} error [mm]')
        ax.grid(True, lw=0.3)
    _mark_changes(axes, run, run.state_sample[sel][0], run.state_sample[sel][-1])
    axes[0].legend(loc='upper right', fontsize=8)
    axes[-1].set_xlabel(f'time in cycle {cycle} [s]')
    fig.suptitle(f'{_label(run)}: tracking error, cycle {cycle}')
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    return out_png


def _mark_changes(axes, run: RunData, first: int, last: int) -> None:
    """A dashed line at each parameter change within samples [first, last], on a time axis
    starting at ``first``, labelled with the parameter's new value."""
    dt = run.sample_period_s or 1.0
    for ch in run.parameter_changes:
        if first <= ch['sample'] <= last:
            t = (ch['sample'] - first) * dt
            for ax in axes:
                ax.axvline(t, color='k', ls='--', lw=0.8)
            axes[0].annotate(f'{ch["name"]} = {ch["value"]}', (t, 1.0),
                             xycoords=('data', 'axes fraction'), fontsize=7,
                             xytext=(2, -10), textcoords='offset points')


def plot_parameters(run: RunData, out_png: str) -> str:
    """The 18 parameter estimates over time, grouped by axis and direction."""
    if len(run.parameters) == 0:
        raise ValueError(f'{run.path}: no controller state recorded')
    t = run.state_time_s - run.state_time_s[0]
    fig, axes = plt.subplots(3, 2, figsize=(10, 8), sharex=True)
    groups = [('inertia', [0, 1]), ('x, + direction', list(range(2, 6))),
              ('y, + direction', list(range(6, 10))), ('x, - direction', list(range(10, 14))),
              ('y, - direction', list(range(14, 18)))]
    for ax, (title, idx) in zip(axes.flat, groups):
        for i in idx:
            ax.plot(t, run.parameters[:, i], lw=0.9, label=PARAMETER_NAMES[i])
        ax.set_title(title, fontsize=9)
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=7, loc='best')
    ax = axes.flat[5]
    ax.plot(t, run.force[:, 0], lw=0.6, label='f_x [N]')
    ax.plot(t, run.force[:, 1], lw=0.6, label='f_y [N]')
    ax.set_title('control force', fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(True, lw=0.3)
    for ax in axes[-1]:
        ax.set_xlabel('time [s]')
    _mark_changes(list(axes.flat), run, run.state_sample[0], run.state_sample[-1])
    fig.suptitle(f'{_label(run)}: parameter estimates (SI units)')
    fig.tight_layout()
    fig.savefig(out_png, dpi=100)
    plt.close(fig)
    return out_png


def plot_cycle_summary(rows_by_label: dict[str, list[dict]], out_png: str) -> str:
    """Max |error| per cycle and axis for one or several runs (log scale)."""
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), sharey=True)
    for label, rows in rows_by_label.items():
        rows = [r for r in rows if not r.get('faulted')]
        c = [r['cycle'] for r in rows]
        axes[0].semilogy(c, [r['x_max_mm'] for r in rows], 'o-', label=label)
        axes[1].semilogy(c, [r['y_max_mm'] for r in rows], 'o-', label=label)
    for ax, name in zip(axes, ('x', 'y')):
        ax.set_xlabel('cycle')
        ax.set_title(f'max |{name} error| [mm]', fontsize=9)
        ax.grid(True, which='both', lw=0.3)
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    return out_png
