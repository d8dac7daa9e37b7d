"""``./xytable reproduce --quick``: the report's structure and the paper's big claims."""
import json
import os

from helpers.cli import xytable


def test_quick_reproduction_report(ros_env, tmp_path):
    out = tmp_path / 'repro'
    env = dict(ros_env, XYTABLE_REPRODUCE_DOMAIN_BASE=str(70))
    proc = xytable(['reproduce', '--quick', '--out', str(out)], env, timeout=900)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    res = json.loads((out / 'results.json').read_text())
    report = (out / 'report.md').read_text()
    for heading in ('## Second cycle, per case', '## Convergence from unknown parameters',
                    "## The paper's claims", '## Where and why the emulation differs'):
        assert heading in report
    assert set(res['cases']) == {'pd', 'coulomb', 'coulomb-adaptive', 'viscous',
                                 'viscous-adaptive', 'full', 'full-adaptive', 'full-80',
                                 'full-80-adaptive', 'full-unknown-adaptive'}
    y2 = {c: e['cycle2_encoder']['y_max_mm']['mean'] for c, e in res['cases'].items()}
    assert y2['pd'] / y2['full-unknown-adaptive'] >= 10.0
    assert y2['pd'] > y2['coulomb'] > y2['viscous'] > y2['full']
    claims = {c['claim']: c['verdict'] for c in res['claims']}
    assert claims['adaptive extended compensation is an order of magnitude better than PD'] == 'reproduced'
    assert len(res['claims']) == 8
    for fig in res['figures']:
        path = out / fig
        assert path.read_bytes()[:4] == b'\x89PNG', fig
        assert f'({fig})' in report
    assert len(res['cases']['full-unknown-adaptive']['per_cycle_encoder']) == 3
    assert os.path.isdir(out / 'bags')
