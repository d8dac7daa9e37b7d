"""``./xytable sweep SPEC.yaml``: grid and random sweeps of the closed loop on Dask.

A spec (YAML, examples in ``sweeps/`` of this package) names a base scenario and the axes of
the sweep; every point is one headless closed loop (the compiled engine by default,
bit-identical to the Python cores) on a Dask ``distributed`` cluster: an embedded
``LocalCluster`` (``--workers N`` processes, one thread each), or an existing scheduler
(``--scheduler tcp://host:8786``, e.g. ``dask scheduler`` + ``dask worker`` on a cluster).

Spec keys::

    name: adaptation_gains
    description: ...
    scenario: full-unknown-adaptive      # base controller overrides (./xytable run --list)
    plant: appendix                      # the emulated table: appendix | rig (a named plant;
    #                                      rig needs engine: python)
    cycles: 4                            # path cycles per run
    sample_rate_hz: 200                  # or put sample_rate_hz in the grid
    engine: numba                        # numba | python
    seeds: [1, 2, 3]
    fixed: {controller.kalman.model: ca} # overrides applied to every point
    grid:                                # cartesian product of these values
      controller.adaptation.convergence_time_s: [0.25, 0.5, 1, 2]
    random:                              # and/or n random points in these ranges
      n: 20
      seed: 0
      params:
        controller.adaptation.detune: {low: 0.5, high: 4, log: true}
    quick: {grid: {...}, seeds: [1], cycles: 2}   # what --quick replaces (a small subset)

Keys: ``controller.<param>`` (the controller node's parameters), ``robust`` (none |
projection | leakage | dead_zone: ROBUST_OPTIONS), ``plant.<axis>.<field>``
(the emulator's true plant, e.g. ``plant.y.coulomb_pos_n``), ``rig.<axis>.<effect>`` and
``rig.delay_samples`` (the real rig's effects over the named plant), ``trajectory.<param>``,
``sample_rate_hz`` and ``ripple``. Each finished point is appended to ``points.jsonl`` in the
output directory at once, so an interrupted sweep resumes where it stopped (points already
there are not run again); at the end ``results.parquet`` (and ``results.csv``) and
``summary.json`` are written.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import random
import time

import yaml
from xytable_contract.codes import DEFAULT_SAMPLE_RATE_HZ

METRIC_KEYS = ('y_max_mm', 'y_rms_mm', 'x_max_mm', 'x_rms_mm')
DIVERGED_MM = 50.0          # a cycle with an error above this is a divergence
# ``robust``: the adaptation's robust options (xytable_control.adaptation), one at a time.
# Leakage pulls theta^ back towards its start at 0.5 /s: slow against the 3.5 s cycle, so the
# estimates still converge; the dead zone stops adaptation while |s| < 1 mm/s, about the
# noise of s at rest (the encoder's quantization through the Kalman prediction).
ROBUST_OPTIONS = {'none': {}, 'projection': {'adaptation.projection': True},
                  'leakage': {'adaptation.leakage_per_s': 0.5},
                  'dead_zone': {'adaptation.dead_zone_mps': 0.001}}


class SpecError(ValueError):
    """The sweep spec is invalid; the message names the key and the fix."""


def load_spec(path: str, quick: bool = False) -> dict:
    """Read and check a spec; with ``quick`` its ``quick:`` block replaces the keys it has."""
    try:
        with open(path, encoding='utf-8') as fh:
            spec = yaml.safe_load(fh) or {}
    except OSError as exc:
        raise SpecError(f'sweep spec {path}: {exc.strerror}') from None
    except yaml.YAMLError as exc:
        raise SpecError(f'sweep spec {path} is not valid YAML: {exc}') from None
    if not isinstance(spec, dict):
        raise SpecError(f'sweep spec {path}: expected a mapping of keys (name, grid, seeds, ...)')
    if quick:
        if not isinstance(spec.get('quick'), dict):
            raise SpecError(f'sweep spec {path} has no quick: block for --quick')
        spec = {**spec, **spec['quick']}
        if 'grid' in spec['quick'] and 'random' not in spec['quick']:
            spec.pop('random', None)
    spec.pop('quick', None)
    known = {'name', 'description', 'scenario', 'plant', 'cycles', 'sample_rate_hz', 'engine',
             'seeds', 'fixed', 'grid', 'random'}
    unknown = sorted(set(spec) - known)
    if unknown:
        raise SpecError(f'sweep spec {path}: unknown keys {unknown}; known: {sorted(known)}')
    spec.setdefault('name', os.path.splitext(os.path.basename(path))[0])
    spec.setdefault('scenario', 'full-unknown-adaptive')
    spec.setdefault('cycles', 4)
    spec.setdefault('sample_rate_hz', DEFAULT_SAMPLE_RATE_HZ)
    spec.setdefault('engine', 'numba')
    spec.setdefault('seeds', [1])
    spec.setdefault('fixed', {})
    spec.setdefault('plant', 'appendix')
    from xytable_hw_sim.plants import named_plant
    try:
        rig = named_plant(str(spec['plant']))
    except ValueError as exc:
        raise SpecError(f'sweep spec {path}: plant: {exc}') from None
    if spec['engine'] not in ('numba', 'python'):
        raise SpecError(f'sweep spec {path}: engine = {spec["engine"]!r}; allowed numba | python')
    if not isinstance(spec['seeds'], list) or not spec['seeds']:
        raise SpecError(f'sweep spec {path}: seeds must be a non-empty list, e.g. [1, 2, 3]')
    for key in list(spec.get('grid', {})) + list(spec.get('random', {}).get('params', {})) \
            + list(spec['fixed']):
        _check_key(path, key)
    if not spec.get('grid') and not spec.get('random'):
        raise SpecError(f'sweep spec {path}: give a grid: and/or a random: block')
    for where in (spec.get('grid') or {}, spec['fixed']):
        values = where.get('robust', [])
        for v in values if isinstance(values, list) else [values]:
            if v not in ROBUST_OPTIONS:
                raise SpecError(f'sweep spec {path}: robust: {v!r}; allowed: '
                                f'{", ".join(ROBUST_OPTIONS)}')
    effects = rig or any(str(k).startswith('rig.') for k in
                         list(spec.get('grid', {})) + list(spec['fixed']))
    if effects and spec['engine'] == 'numba':
        raise SpecError(f'sweep spec {path}: the real rig\'s effects (plant: {spec["plant"]}, '
                        'rig.* keys) need engine: python (the compiled engine mirrors the '
                        'Appendix plant)')
    return spec


def _check_key(path: str, key: str) -> None:
    head = key.split('.', 1)[0]
    if key in ('sample_rate_hz', 'ripple', 'robust') or head in ('controller', 'trajectory'):
        return
    parts = key.split('.')
    if head in ('plant', 'rig') and len(parts) == 3 and parts[1] in ('x', 'y'):
        return
    if key == 'rig.delay_samples':
        return
    raise SpecError(f'sweep spec {path}: key {key!r}: use controller.<param>, '
                    'plant.<x|y>.<field>, rig.<x|y>.<effect>, trajectory.<param>, sample_rate_hz '
                    'or ripple')


def points(spec: dict) -> list[dict]:
    """Every point of the sweep: {'params': {key: value}, 'seed': s, 'key': id}."""
    combos = []
    grid = spec.get('grid') or {}
    if grid:
        names = list(grid)
        for values in itertools.product(*(grid[n] if isinstance(grid[n], list) else [grid[n]]
                                          for n in names)):
            combos.append(dict(zip(names, values)))
    rnd = spec.get('random') or {}
    if rnd:
        rng = random.Random(rnd.get('seed', 0))
        for _ in range(int(rnd.get('n', 10))):
            p = {}
            for name, r in rnd['params'].items():
                lo, hi = float(r['low']), float(r['high'])
                if r.get('log'):
                    p[name] = math.exp(rng.uniform(math.log(lo), math.log(hi)))
                else:
                    p[name] = rng.uniform(lo, hi)
            combos.append(p)
    out = []
    for combo in combos:
        params = {**spec['fixed'], **combo}
        for seed in spec['seeds']:
            key = {'p': params, 's': seed, 'c': spec['cycles'], 'r': spec['sample_rate_hz'],
                   'sc': spec['scenario'], 'e': spec['engine']}
            if spec.get('plant', 'appendix') != 'appendix':   # the Appendix's keys unchanged
                key['pl'] = spec['plant']
            text = json.dumps(key, sort_keys=True)
            out.append({'params': params, 'seed': int(seed),
                        'key': hashlib.sha1(text.encode()).hexdigest()[:16]})
    return out


def run_point(spec: dict, point: dict) -> dict:
    """One closed loop (runs on a Dask worker); returns the result row."""
    from xytable_bringup.engine.headless import run_headless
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
    row = {'key': point['key'], 'seed': point['seed'], **point['params'], 'error': ''}
    t0 = time.perf_counter()
    try:
        r = run_headless(ctl, traj, seed=point['seed'], ripple=ripple, sample_rate_hz=rate,
                         plant_overrides=plant, engine=spec['engine'])
    except (ValueError, OSError) as exc:     # a refused configuration: reported, not fatal
        row.update(error=str(exc), diverged=True, wall_s=time.perf_counter() - t0)
        return row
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
    row['wall_s'] = time.perf_counter() - t0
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
