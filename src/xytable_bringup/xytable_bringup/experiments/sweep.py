"""``./xytable sweep SPEC.yaml``: grid and random sweeps of the closed loop on Dask.

A spec (YAML, examples in ``sweeps/`` of this package) names a base scenario and the axes of
the sweep; every point is one headless closed loop (the compiled engine by default,
bit-identical to the Python cores) on a Dask ``distributed`` cluster: an embedded
``LocalCluster`` (``--workers N`` processes, one thread each), or an existing scheduler
(``--scheduler tcp://host:8786``, e.g. ``dask scheduler`` + ``dask worker`` on a cluster).

The spec's keys and their checks: :mod:`sweep_spec`. Each finished point is appended to ``points.jsonl`` in the
output directory at once, so an interrupted sweep resumes where it stopped (points already
there are not run again); at the end ``results.parquet`` (and ``results.csv``) and
``summary.json`` are written.
"""
from __future__ import annotations

import json
import math
import os
import time

from xytable_bringup.experiments.sweep_spec import load_spec, points, ROBUST_OPTIONS

METRIC_KEYS = ('y_max_mm', 'y_rms_mm', 'x_max_mm', 'x_rms_mm')
DIVERGED_MM = 50.0          # a cycle with an error above this is a divergence


def point_inputs(spec: dict, point: dict) -> tuple[dict, dict, dict, float, bool]:
    """A point's closed loop: (controller overrides, plant overrides, trajectory overrides,
    sample rate [Hz], ripple on)."""
    from xytable_bringup.graph.scenarios import scenario_overrides
    ctl = scenario_overrides(spec['scenario'])
    plant, traj = {'plant': spec.get('plant', 'appendix')}, {'cycles': int(spec['cycles'])}
    rate, ripple = float(spec['sample_rate_hz']), True
    for key, value in point['params'].items():
        head, _, rest = key.partition('.')
        if key == 'sample_rate_hz':
            rate = float(value)
        elif key == 'ripple':
            ripple = bool(value)
        elif head == 'controller':
            ctl[rest] = value
        elif key == 'robust':
            if value not in ROBUST_OPTIONS:
                raise ValueError(f'robust = {value!r}; allowed: {", ".join(ROBUST_OPTIONS)}')
            ctl.update(ROBUST_OPTIONS[value])
        elif head == 'trajectory':
            traj[rest] = value
        elif head == 'plant':
            plant[rest] = value
        elif head == 'rig':
            plant[key] = value
    return ctl, plant, traj, rate, ripple


def run_point(spec: dict, point: dict) -> dict:
    """One closed loop (runs on a Dask worker); returns the result row."""
    from xytable_bringup.engine.headless import run_headless
    ctl, plant, traj, rate, ripple = point_inputs(spec, point)
    row = {'key': point['key'], 'seed': point['seed'], **point['params'], 'error': ''}
    t0 = time.perf_counter()
    try:
        r = run_headless(ctl, traj, seed=point['seed'], ripple=ripple, sample_rate_hz=rate,
                         plant_overrides=plant, engine=spec['engine'])
    except (ValueError, OSError) as exc:     # a refused configuration: reported, not fatal
        row.update(error=str(exc), diverged=True, wall_s=time.perf_counter() - t0)
        return row
    row.update(run_metrics(r, rate))
    row['wall_s'] = time.perf_counter() - t0
    return row


def run_metrics(r, rate: float) -> dict:
    """A headless run's row: per-cycle errors (last, cycle 2, worst), divergence,
    saturation, chatter and convergence."""
    row = {}
    cycles = r.cycle_stats(truth=True)
    encoder = r.cycle_stats(truth=False)       # what the rig measures (on the rig plant: the
    if encoder:                                # motor side; the truth is the carriage)
        row['last_encoder_y_max_mm'] = encoder[-1]['y_max_mm']
        row['cycle2_encoder_y_max_mm'] = next(
            (c['y_max_mm'] for c in encoder if c['cycle'] == 2), encoder[-1]['y_max_mm'])
    finite = bool(all(math.isfinite(c['y_max_mm']) and math.isfinite(c['x_max_mm'])
                      for c in cycles)) and not bool((r.da != r.da).any())
    last = cycles[-1] if cycles else {}
    c2 = next((c for c in cycles if c['cycle'] == 2), last)
    for k in METRIC_KEYS:
        row[f'last_{k}'] = last.get(k, math.nan)
        row[f'cycle2_{k}'] = c2.get(k, math.nan)
    worst = max((max(c['x_max_mm'], c['y_max_mm']) for c in cycles), default=math.nan)
    row['worst_max_mm'] = worst
    row['diverged'] = (not finite) or not worst <= DIVERGED_MM
    # saturation: samples at a DA limit (the controller's default range)
    row['saturated_fraction'] = float(((abs(r.da) >= 2047).any(axis=1)).mean())
    # chatter: sign changes of the y command per second over the last cycle
    sel = r.cycle == (last.get('cycle', 0))
    dy = r.da[sel, 1]
    row['chatter_per_s'] = float((dy[1:] * dy[:-1] < 0).sum() / max(sel.sum() / rate, 1e-9))
    # convergence: first cycle whose y max is within 2x of the last cycle's
    final = last.get('y_max_mm', math.nan)
    row['converged_cycle'] = next((c['cycle'] for c in cycles
                                   if c['y_max_mm'] <= 2.0 * final), math.nan)
    return row


def _done(path: str) -> dict[str, dict]:
    rows = {}
    if os.path.exists(path):
        with open(path, encoding='utf-8') as fh:
            for line in fh:
                line = line.strip()
                if not line:
                    continue
                try:
                    row = json.loads(line)
                except json.JSONDecodeError:
                    continue            # a line cut by an interruption: that point reruns
                rows[row['key']] = row
    return rows


def sweep(spec_path: str, out: str, workers: int | None = None, scheduler: str | None = None,
          quick: bool = False, progress: bool = True, log=print) -> dict:
    """Run (or resume) a sweep; return the summary."""
    from distributed import as_completed, Client, LocalCluster
    spec = load_spec(spec_path, quick)
    plan = points(spec)
    os.makedirs(out, exist_ok=True)
    jsonl = os.path.join(out, 'points.jsonl')
    done = _done(jsonl)
    todo = [p for p in plan if p['key'] not in done]
    log(f'[xytable] sweep {spec["name"]}: {len(plan)} points ({len(done)} done before), '
        f'{spec["engine"]} engine, into {out}')
    t0 = time.monotonic()
    cluster = None
    if todo:
        if scheduler:
            client = Client(scheduler, timeout='30s')
        else:
            n = workers or max(1, os.cpu_count() or 1)
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=40)
            client = Client(cluster)
        try:
            where = scheduler or f'an embedded LocalCluster of {len(client.scheduler_info()["workers"])} workers'
            log(f'[xytable] sweep: {len(todo)} points on {where}')
            futures = client.map(run_point, [spec] * len(todo), todo, pure=False)
            bar = None
            if progress:
                from tqdm import tqdm
                bar = tqdm(total=len(todo), unit='run', desc=spec['name'])
            with open(jsonl, 'a', encoding='utf-8') as fh:
                for fut in as_completed(futures):
                    row = fut.result()
                    fh.write(json.dumps(row) + '\n')
                    fh.flush()
                    done[row['key']] = row
                    if bar is not None:
                        bar.update(1)
            if bar is not None:
                bar.close()
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    rows = [done[p['key']] for p in plan]
    summary = _write_results(spec, rows, out, time.monotonic() - t0)
    log(f'[xytable] sweep: done in {summary["wall_s"]:.1f} s; {out}/results.parquet, summary.json')
    return summary


def _write_results(spec: dict, rows: list[dict], out: str, wall: float) -> dict:
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq
    names = sorted({k for r in rows for k in r})
    table = pa.table({k: [r.get(k) for r in rows] for k in names})
    pq.write_table(table, os.path.join(out, 'results.parquet'))
    pacsv.write_csv(table, os.path.join(out, 'results.csv'))
    ok = [r for r in rows if not r.get('diverged')]
    best = min(ok, key=lambda r: r['last_y_max_mm'], default=None)
    summary = {'name': spec['name'], 'points': len(rows), 'diverged': len(rows) - len(ok),
               'engine': spec['engine'], 'scenario': spec['scenario'], 'cycles': spec['cycles'],
               'wall_s': wall, 'best': best,
               'axes': {k: sorted({r[k] for r in rows if k in r}, key=str)
                        for k in (spec.get('grid') or {})}}
    with open(os.path.join(out, 'summary.json'), 'w', encoding='utf-8') as fh:
        json.dump(summary, fh, indent=2, default=str)
    return summary
