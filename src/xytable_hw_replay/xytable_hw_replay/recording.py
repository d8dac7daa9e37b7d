"""The recording a replay hardware plays: a bag's encoder counts, checked (pure: no rclpy;
the bag is read with xytable_analysis.bag_io)."""
from __future__ import annotations

import os


def recorded_counts(path: str, sample_period_s: float) -> list[tuple[int, int]]:
    """The encoder counts of a bag, one pair per sample from 0 on; ValueError naming the
    bag and the fix when there is none, it misses samples or was sampled at another rate."""
    from xytable_analysis.bag_io import BagError, load_run
    if not path:
        raise ValueError('parameter replay_bag is empty; give the bag to replay: '
                         '--set hw_sim.replay_bag=BAG (a bag of ./xytable run)')
    if not os.path.exists(path):
        raise ValueError(f'parameter replay_bag = {path!r}: no such bag; record one with '
                         './xytable run --bag PATH')
    try:
        run = load_run(path)
    except BagError as exc:
        raise ValueError(f'parameter replay_bag = {path!r}: {exc}') from None
    samples = [int(s) for s in run.encoder_sample]
    if not samples or samples != list(range(len(samples))):
        raise ValueError(f'parameter replay_bag = {path!r}: its table/encoder stream is not '
                         'samples 0, 1, 2, ... (a cut or empty bag; ./xytable repair says what '
                         'it holds)')
    if abs(run.sample_period_s - sample_period_s) > 1e-9 * sample_period_s:
        raise ValueError(f'parameter replay_bag = {path!r} was sampled at '
                         f'{1.0 / run.sample_period_s:g} Hz, this run at '
                         f'{1.0 / sample_period_s:g} Hz; use --sample-rate '
                         f'{1.0 / run.sample_period_s:g}')
    return [(int(x), int(y)) for x, y in run.encoder_counts]


def check_params(params: dict) -> None:
    """The run's check of a replay hardware's parameters before any process starts; the bag's
    path made absolute (the node's process may start elsewhere)."""
    recorded_counts(params['replay_bag'], 1.0 / float(params['sample_rate_hz']))
    params['replay_bag'] = os.path.abspath(params['replay_bag'])
