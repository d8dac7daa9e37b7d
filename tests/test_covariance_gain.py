"""The covariance gain (xytable_control/adaptation.py) on the headless closed loop: the
issue's convergence target (both engines are compared in test_headless_jit.py)."""


def test_the_covariance_gain_converges_within_one_cycle_of_the_floor():
    """From 0 %, 200 Hz, seeds 1-3: cycle-2 y max within 1.5x the fixed-nominal floor of the
    same seed (the issue's target; the diagonal rule reaches 1.89x on seed 1)."""
    from xytable_bringup.engine.headless import run_headless
    fixed = {'mode': 'fixed', 'initial_fraction': 1.0}
    cov = {'adaptation.gain': 'covariance', 'initial_fraction': 0.0}
    for seed in (1, 2, 3):
        floor = run_headless(fixed, {'cycles': 2}, seed=seed).cycle_stats()[1]['y_max_mm']
        adapted = run_headless(cov, {'cycles': 2}, seed=seed).cycle_stats()[1]['y_max_mm']
        assert adapted <= 1.5 * floor, (seed, adapted, floor)
