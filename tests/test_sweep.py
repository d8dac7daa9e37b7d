"""./xytable sweep: the embedded Dask cluster, an external scheduler, resuming, bad specs."""
import json
import os
import re
import subprocess
import sys
import time

import pytest

from helpers.cli import ROOT, xytable

SPEC = os.path.join(ROOT, 'src', 'xytable_bringup', 'sweeps', 'adaptation_gains.yaml')


def _rows(out):
    import pyarrow.parquet as pq
    table = pq.read_table(os.path.join(out, 'results.parquet')).to_pylist()
    return {r['key']: r for r in table}


def test_quick_sweep_on_the_embedded_cluster_and_resume(tmp_path):
    out = str(tmp_path / 'quick')
    proc = xytable(['sweep', SPEC, '--quick', '--workers', '2', '--out', out, '--no-progress'],
                   dict(os.environ), timeout=600, check=True)
    assert 'LocalCluster of 2 workers' in proc.stdout, proc.stdout
    summary = json.load(open(os.path.join(out, 'summary.json')))
    assert summary['points'] == 4 and summary['diverged'] == 0       # 2 T_a x 2 seeds
    rows = _rows(out)
    assert len(rows) == 4
    # a point is the headless closed loop it names
    from xytable_bringup.headless import run_headless
    r = next(r for r in rows.values()
             if r['controller.adaptation.convergence_time_s'] == 2.0 and r['seed'] == 2)
    ref = run_headless({'mode': 'adaptive', 'friction_model': 'full', 'direction_dependent': True,
                        'initial_fraction': 0.0, 'adaptation.convergence_time_s': 2.0},
                       {'cycles': 2}, seed=2, engine='numba').cycle_stats()
    assert r['last_y_max_mm'] == ref[-1]['y_max_mm']
    # interrupted after two points: a rerun only runs the other two, with the same results
    lines = open(os.path.join(out, 'points.jsonl')).read().splitlines()
    with open(os.path.join(out, 'points.jsonl'), 'w') as fh:
        fh.write('\n'.join(lines[:2]) + '\n' + lines[2][:20])       # and a cut line
    proc = xytable(['sweep', SPEC, '--quick', '--workers', '2', '--out', out, '--no-progress'],
                   dict(os.environ), timeout=600, check=True)
    assert '(2 done before)' in proc.stdout and '2 points on' in proc.stdout, proc.stdout
    again = _rows(out)
    assert {k: v['last_y_max_mm'] for k, v in again.items()} == \
           {k: v['last_y_max_mm'] for k, v in rows.items()}


def test_sweep_on_an_external_scheduler(tmp_path):
    env = dict(os.environ)
    sched = subprocess.Popen([sys.executable, '-m', 'distributed.cli.dask_scheduler', '--host',
                              '127.0.0.1', '--port', '0', '--no-dashboard'], env=env,
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    workers = None
    try:
        address = None
        deadline = time.monotonic() + 60
        while address is None and time.monotonic() < deadline:
            line = sched.stdout.readline()
            m = re.search(r'Scheduler at:\s+(tcp://\S+)', line)
            if m:
                address = m.group(1)
        assert address, 'the scheduler did not report its address'
        workers = subprocess.Popen([sys.executable, '-m', 'distributed.cli.dask_worker', address,
                                    '--nworkers', '2', '--nthreads', '1', '--no-dashboard'],
                                   env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        out = str(tmp_path / 'ext')
        proc = xytable(['sweep', SPEC, '--quick', '--scheduler', address, '--out', out,
                        '--no-progress'], env, timeout=600, check=True)
        assert address in proc.stdout
        summary = json.load(open(os.path.join(out, 'summary.json')))
        assert summary['points'] == 4 and summary['diverged'] == 0
    finally:
        for p in (workers, sched):
            if p is not None:
                p.terminate()
                try:
                    p.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    p.kill()


@pytest.mark.parametrize('text,message', [
    ('grid: {controller.adaptation.convergence_time_s: [1]}\nbogus: 1\n', "unknown keys ['bogus']"),
    ('grid: {plant.z.mass_kg: [1]}\n', "key 'plant.z.mass_kg'"),
    ('seeds: [1]\n', 'give a grid: and/or a random: block'),
    ('grid: [1, 2\n', 'not valid YAML'),
])
def test_bad_spec_is_refused_with_the_key(tmp_path, text, message):
    spec = tmp_path / 'bad.yaml'
    spec.write_text(text)
    proc = xytable(['sweep', str(spec), '--out', str(tmp_path / 'o')], dict(os.environ))
    assert proc.returncode == 2 and message in proc.stderr, proc.stderr


def test_missing_spec_file_is_named(tmp_path):
    proc = xytable(['sweep', str(tmp_path / 'none.yaml')], dict(os.environ))
    assert proc.returncode == 2 and 'none.yaml' in proc.stderr
