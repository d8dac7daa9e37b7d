"""./xytable sweep: the embedded Dask cluster, an external scheduler, resuming, bad specs."""
import json
import os
import re
import subprocess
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
    # a point is the closed loop it names: the same figure from the pure-Python reference
    # cores (not the compiled engine the sweep runs on), for the scenario spelled out here
    from xytable_bringup.engine.headless import run_headless
    r = next(r for r in rows.values()
             if r['controller.adaptation.convergence_time_s'] == 2.0 and r['seed'] == 2)
    ref = run_headless({'mode': 'adaptive', 'friction_model': 'full', 'direction_dependent': True,
                        'initial_fraction': 0.0, 'adaptation.convergence_time_s': 2.0},
                       {'cycles': 2}, seed=2, engine='python').cycle_stats()
    assert r['last_y_max_mm'] == ref[-1]['y_max_mm']
    other = next(r for r in rows.values()
                 if r['controller.adaptation.convergence_time_s'] != 2.0 and r['seed'] == 2)
    assert other['last_y_max_mm'] != r['last_y_max_mm']      # the grid's axis took effect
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


def plain_shell_env() -> dict:
    """The environment of a new shell: this process's, less everything the workspace's
    environment (./xytable, install/setup.sh) put in."""
    drop = ('VIRTUAL_ENV', 'PYTHONPATH', 'AMENT_PREFIX_PATH', 'CMAKE_PREFIX_PATH',
            'LD_LIBRARY_PATH', 'PYTHONDONTWRITEBYTECODE', '_ROS_WHEELS_BOOTSTRAP_COMPLETE')
    env = {k: v for k, v in os.environ.items()
           if k not in drop and not k.startswith(('COLCON', 'ROS_', 'XYTABLE'))}
    env['PATH'] = os.pathsep.join(p for p in os.environ['PATH'].split(os.pathsep)
                                  if not p.startswith(ROOT))
    return env


def test_sweep_on_a_cluster_started_as_the_readme_says(tmp_path):
    """README, "A Dask cluster": ./xytable dask scheduler, ./xytable dask worker ADDRESS and
    ./xytable sweep --scheduler ADDRESS, each from a plain shell."""
    env = plain_shell_env()
    cmd = os.path.join(ROOT, 'xytable')
    sched = subprocess.Popen([cmd, 'dask', 'scheduler', '--host', '127.0.0.1', '--port', '0'],
                             cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                             text=True)
    workers = None
    try:
        address = None
        deadline = time.monotonic() + 120
        while address is None and time.monotonic() < deadline:
            line = sched.stdout.readline()
            m = re.search(r'Scheduler at:\s+(tcp://\S+)', line)
            if m:
                address = m.group(1)
        assert address, 'the scheduler did not report its address'
        workers = subprocess.Popen([cmd, 'dask', 'worker', address, '--nworkers', '2'], cwd=ROOT,
                                   env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        out = str(tmp_path / 'ext')
        proc = subprocess.run([cmd, 'sweep', SPEC, '--quick', '--scheduler', address, '--out',
                               out, '--no-progress'], cwd=ROOT, env=env, capture_output=True,
                              text=True, timeout=600)
        assert proc.returncode == 0, proc.stdout + proc.stderr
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
