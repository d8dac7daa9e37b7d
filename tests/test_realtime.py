"""Realtime mode judged as its user judges it: tracking against lockstep for the same seed."""
import json

from helpers.cli import xytable


def _summary(bag, env):
    return json.loads(xytable(['analyze', bag, '--json'], env, check=True).stdout)


def _last_cycle_y_max(summary):
    rows = [r for r in summary['cycles_truth'] if not r.get('faulted')]
    assert rows and len(rows) == len(summary['cycles_truth']), summary['cycles_truth']
    return rows[-1]['y_max_mm']


def test_headline_in_realtime_tracks_like_lockstep(reference_runs, ros_env, tmp_path):
    """Full adaptive from unknown parameters (the headline) at 200 Hz on the wall clock: the
    last cycle's y max is within 2x of the lockstep run with the same seed. PD-level control
    (~20x) or a diverged adaptation (~100x) cannot meet this bound."""
    bag = str(tmp_path / 'rt')
    proc = xytable(['run', '--mode', 'realtime', '--cycles', '2', '--seed', '5', '--bag', bag],
                   ros_env, timeout=180)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    rt, ls = _summary(bag, ros_env), _summary(reference_runs['adaptive'], ros_env)
    ratio = _last_cycle_y_max(rt) / _last_cycle_y_max(ls)
    assert ratio <= 2.0, (ratio, rt['cycles_truth'], rt['hardware'], rt['controller'])
    # every instant was sampled and published: no index gap in the bag, and the controller
    # never had to hold zero output
    assert rt['encoder_gaps'] == 0, rt['hardware']
    assert rt['controller']['held'] == '0', rt['controller']
