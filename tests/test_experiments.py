"""The rig experiments' judgement, on synthetic rows (xytable_bringup.experiments.rig): the
fastest stable T_a is the smallest from which every slower one is stable, and the
recommendation is the best configuration at twice its fastest stable T_a."""
from xytable_bringup.experiments.rig import recommend, recommended_sets, stability_map


def _row(gain, robust, ta, seed, diverged=False, sat=0.0, y=1.0):
    return {'controller.adaptation.gain': gain, 'robust': robust,
            'controller.adaptation.convergence_time_s': ta, 'seed': seed, 'diverged': diverged,
            'saturated_fraction': sat, 'last_encoder_y_max_mm': y}


def test_the_fastest_stable_t_a_needs_every_seed_and_every_slower_t_a_stable():
    rows = []
    for ta, bad in ((0.1, True), (0.2, False), (0.3, True), (0.5, False), (1.0, False)):
        rows += [_row('covariance', 'none', ta, 1), _row('covariance', 'none', ta, 2,
                                                         sat=0.02 if bad else 0.0)]
    m = stability_map(rows)['covariance/none']
    assert [c['stable'] for c in m['cells']] == [False, True, False, True, True]
    assert m['fastest_stable_T_a'] == 0.5          # 0.2 is stable, but 0.3 above it is not


def test_the_recommendation_is_the_best_at_twice_the_fastest_stable_t_a():
    rows = []
    for ta in (0.2, 0.5, 1.0, 2.0):
        rows += [_row('covariance', 'none', ta, 1, diverged=ta < 0.5, y=1.0 + ta),
                 _row('diagonal', 'leakage', ta, 1, y=0.5 + ta)]
    rec = recommend(stability_map(rows))
    assert rec['gain'] == 'diagonal' and rec['robust'] == 'leakage' and rec['T_a'] == 0.5
    assert rec['fastest_stable_T_a'] == 0.2
    assert recommended_sets(rec) == ['controller.adaptation.gain=diagonal',
                                     'controller.adaptation.convergence_time_s=0.5',
                                     'controller.adaptation.leakage_per_s=0.5']
