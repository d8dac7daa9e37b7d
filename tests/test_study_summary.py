"""The adaptation study's choice of the default (study.adaptation_summary) on synthetic rows:
the divergence margin per gain, stability at every rate, and the smallest worst-seed ratio."""
from xytable_bringup.experiments.study import adaptation_summary, GAIN_KEY, TA_KEY


def _row(gain, rate, ta, seed, c2, diverged=False, last=0.3):
    return {GAIN_KEY: gain, 'sample_rate_hz': rate, TA_KEY: ta, 'seed': seed,
            'cycle2_y_max_mm': c2, 'last_y_max_mm': last, 'diverged': diverged,
            'saturated_fraction': 0.0, 'chatter_per_s': 5.0}


def _floor(rate, seed, v=0.3):
    return {'sample_rate_hz': rate, 'seed': seed, 'cycle2_y_max_mm': v,
            'controller.kalman.input': 'net', 'controller.friction_switch': 'reference'}


def test_the_choice_respects_each_gains_divergence_boundary_and_every_rate():
    floor = [_floor(r, s) for r in (200, 1000) for s in (1, 2)]
    rows = []
    for s in (1, 2):
        rows += [_row('diagonal', 200, 0.1, s, 900.0, diverged=True),   # boundary 0.1 s
                 _row('diagonal', 200, 0.3, s, 0.35),     # best ratio, but < 4 x 0.1 s
                 _row('diagonal', 200, 0.5, s, 0.6),
                 _row('covariance', 200, 0.2, s, 0.36),   # diverges at 1 kHz: excluded
                 _row('covariance', 200, 0.5, s, 0.4),
                 _row('diagonal', 1000, 0.3, s, 0.3), _row('diagonal', 1000, 0.5, s, 0.3),
                 _row('diagonal', 1000, 0.1, s, 0.3),
                 _row('covariance', 1000, 0.2, s, 500.0, diverged=True),
                 _row('covariance', 1000, 0.5, s, 0.3)]
    summary = adaptation_summary(rows, floor)
    assert summary['diverged_at_or_below'] == {'diagonal': 0.1, 'covariance': 0.0}
    chosen = summary['chosen']
    assert (chosen['gain'], chosen['ta']) == ('covariance', 0.5)
    assert chosen['ratio_max'] == 0.4 / 0.3 and chosen['diverged'] == 0
    assert {(t['gain'], t['rate'], t['ta']) for t in summary['table']} >= {
        ('diagonal', 200.0, 0.1), ('covariance', 1000.0, 0.2)}
