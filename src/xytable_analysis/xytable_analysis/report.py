"""Text and JSON output of ``./xytable analyze``."""
from __future__ import annotations

import json
import os

from xytable_analysis.bag_io import BagError, ENCODER, load_run
from xytable_analysis.metrics import summary
from xytable_analysis import plots


def require_samples(run):
    """The run, if its bag holds encoder samples; else BagError saying what it holds."""
    if len(run.encoder_sample):
        return run
    held = ', '.join(f'{t} {n}' for t, n in sorted(run.topics.items()) if n) or 'no messages'
    raise BagError(f'{run.path}: no encoder samples ({ENCODER}) to analyse; the bag holds '
                   f'{held}. A run that never started sampling, or a bag cut off before its '
                   'first samples were written (./xytable repair reports what it recovered)')


def cycle_table(rows: list[dict], title: str = '') -> str:
    """A fixed-width per-cycle table of max and RMS error per axis [mm]."""
    out = [title] if title else []
    out.append(f'{"cycle":>5}  {"x max":>8} {"x rms":>8}  {"y max":>8} {"y rms":>8}   [mm]')
    for r in rows:
        if r.get('faulted'):
            out.append(f'{r["cycle"]:>5}  faulted: {r["note"]}')
            continue
        note = f'   ({r["held"]} held samples left out)' if r.get('held') else ''
        out.append(f'{r["cycle"]:>5}  {r["x_max_mm"]:8.3f} {r["x_rms_mm"]:8.3f}  '
                   f'{r["y_max_mm"]:8.3f} {r["y_rms_mm"]:8.3f}{note}')
    return '\n'.join(out)


def change_table(changes: list[dict]) -> str:
    """The parameters set during the run, with the sample each took effect at."""
    out = ['parameters set during the run (ros2 param set):',
           f'{"sample":>8} {"time [s]":>9} {"cycle":>5}  node / parameter: before -> after']
    for c in changes:
        cycle = '-' if c.get('cycle') is None else c['cycle']
        out.append(f'{c["sample"]:>8} {c["time_s"]:9.3f} {cycle:>5}  {c["node"]} '
                   f'{c["name"]}: {c["previous"]} -> {c["value"]}')
    return '\n'.join(out)


def comparison_table(summaries: list[dict], cycle: int = 2) -> str:
    """Several bags side by side: one row per bag, the given cycle."""
    head = f'{"bag":<32} {"scenario":<22} {"x max":>7} {"x rms":>7} {"y max":>7} {"y rms":>7}  cycle {cycle} [mm]'
    lines = [head]
    for s in summaries:
        row = next((r for r in s['cycles'] if r['cycle'] == cycle), None)
        name = os.path.basename(os.path.normpath(s['bag']))[:32]
        if row is not None and row.get('faulted'):
            lines.append(f'{name:<32} {str(s["scenario"]):<22} (cycle {cycle} faulted)')
            continue
        if row is None:
            lines.append(f'{name:<32} {str(s["scenario"]):<22} (no cycle {cycle})')
            continue
        lines.append(f'{name:<32} {str(s["scenario"]):<22} {row["x_max_mm"]:7.3f} '
                     f'{row["x_rms_mm"]:7.3f} {row["y_max_mm"]:7.3f} {row["y_rms_mm"]:7.3f}')
    return '\n'.join(lines)


def analyze(paths: list[str], as_json: bool = False, plot_dir: str | None = None,
            cycle: int = 2) -> str:
    """Analyse bags; return the text (or JSON) to print. Raises BagError for a bad bag."""
    runs = [require_samples(load_run(p)) for p in paths]
    sums = [summary(r) for r in runs]
    if plot_dir:
        os.makedirs(plot_dir, exist_ok=True)
        by_label = {}
        for run, s in zip(runs, sums):
            stem = os.path.basename(os.path.normpath(run.path))
            figs = []
            if any(r['cycle'] == cycle for r in s['cycles']):
                figs.append(plots.plot_cycle_error(run, os.path.join(plot_dir, f'{stem}_error_cycle{cycle}.png'), cycle))
            if len(run.parameters):
                figs.append(plots.plot_parameters(run, os.path.join(plot_dir, f'{stem}_parameters.png')))
            s['figures'] = figs
            by_label[stem] = s['cycles']
        summary_png = plots.plot_cycle_summary(by_label, os.path.join(plot_dir, 'cycles.png'))
        for s in sums:
            s.setdefault('figures', []).append(summary_png)
    if as_json:
        return json.dumps(sums[0] if len(sums) == 1 else sums, indent=2)
    blocks = []
    for s in sums:
        lines = [f'bag {s["bag"]}: scenario {s["scenario"]}, seed {s["seed"]}, '
                 f'{s["clock_mode"]}, {s["sample_rate_hz"] or 0:g} Hz, {s["samples"]} samples']
        lines.append(cycle_table(s['cycles'], 'tracking error from the encoder:'))
        if s['cycles_truth']:
            lines.append(cycle_table(s['cycles_truth'], 'true tracking error (emulator truth):'))
        lines.append(f'control effort RMS: x {s["force_rms_n"][0]:.1f} N, y {s["force_rms_n"][1]:.1f} N; '
                     f'saturated samples: x {s["saturated_samples"][0]}, y {s["saturated_samples"][1]}')
        if s['hardware']:
            lines.append('hardware: ' + ', '.join(f'{k} {v}' for k, v in s['hardware'].items() if v not in (None, '')))
        if s['controller']:
            lines.append('controller: ' + ', '.join(f'{k} {v}' for k, v in s['controller'].items()))
        if s.get('parameter_changes'):
            lines.append(change_table(s['parameter_changes']))
        if s['final_parameters']:
            fp = s['final_parameters']
            lines.append('final estimates: ' + ', '.join(f'{k} {fp[k]:.3g}' for k in list(fp)[:6]) + ', ...')
        for f in s.get('figures', []):
            lines.append(f'figure: {f}')
        blocks.append('\n'.join(lines))
    if len(sums) > 1:
        blocks.append(comparison_table(sums, cycle))
    return '\n\n'.join(blocks)
