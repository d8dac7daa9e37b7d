"""A sweep spec (``./xytable sweep SPEC.yaml``): read, checked and expanded into its points.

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
``sample_rate_hz`` and ``ripple``.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import random

import yaml
from xytable_contract.codes import DEFAULT_SAMPLE_RATE_HZ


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
    spec = _read(path, quick)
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
    _check(path, spec)
    return spec


def _read(path: str, quick: bool) -> dict:
    """The spec file's mapping, with its quick: block applied (``quick``) and removed."""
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
    return spec


def _check(path: str, spec: dict) -> None:
    """The spec's values: plant, engine, seeds, keys, robust options, and an engine that
    mirrors the plant."""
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
