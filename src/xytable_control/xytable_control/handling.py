"""How long the controller takes to answer a sample (pure: durations are passed in).

The handling time of a sample is from the moment its encoder message is taken from DDS to the
moment its setpoint is published: decode, input gate, Kalman, law, encode and publish, in
this process only (the transport is the ping-pong's, the wake-up the scheduler's). Kept for
the whole run as a histogram: 1 us bins below ``FINE_US``, ``COARSE_US`` bins above it up to
``MAX_US`` (longer ones in the last bin, and in ``max_us``). A percentile is exact to the
microsecond below ``FINE_US`` at any run length, and reading one scans at most a few thousand
bins: the diagnostics that report it run between two samples.
"""
from __future__ import annotations

import math

FINE_US = 2000
COARSE_US = 100
MAX_US = 50_000
_BINS = FINE_US + (MAX_US - FINE_US) // COARSE_US + 1


def _bin(us: int) -> int:
    if us < FINE_US:
        return us
    return min(FINE_US + (us - FINE_US) // COARSE_US, _BINS - 1)


def _lower_edge_us(index: int) -> int:
    return index if index < FINE_US else FINE_US + (index - FINE_US) * COARSE_US


class HandlingTimes:
    """Per-sample durations of one run [us], reported as ``<name>_p50_us`` and so on: the
    handling (``handling``), or a part of it (the node also times its update, ``update``)."""

    def __init__(self, name: str = 'handling') -> None:
        self.name = name
        self._bins = [0] * _BINS            # a list: one increment is the sample path's cost
        self.count = 0
        self.max_us = 0

    def note(self, ns: int) -> None:
        """One sample handled in ``ns`` nanoseconds."""
        us = ns // 1000
        self._bins[us if us < FINE_US else _bin(us)] += 1
        self.count += 1
        if us > self.max_us:
            self.max_us = us

    def percentiles_us(self, *qs: float) -> list[int]:
        """The qs-th percentiles (0-100, ascending) [us; the lower edge of a coarse bin], -1
        each before the first sample; one pass that stops at the highest."""
        if not self.count:
            return [-1] * len(qs)
        ranks = [max(1, math.ceil(q / 100.0 * self.count)) for q in qs]
        out, seen, i = [], 0, 0
        for index, n in enumerate(self._bins):
            seen += n
            while i < len(ranks) and seen >= ranks[i]:
                out.append(_lower_edge_us(index))
                i += 1
            if i == len(ranks):
                break
        return out

    def values(self) -> dict:
        """The /diagnostics values."""
        p50, p99 = self.percentiles_us(50.0, 99.0)
        n = self.name
        return {f'{n}_p50_us': p50, f'{n}_p99_us': p99, f'{n}_max_us': self.max_us,
                f'{n}_count': self.count}
