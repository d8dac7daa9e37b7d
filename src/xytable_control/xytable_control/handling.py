"""How long the controller takes to answer a sample (pure: durations are passed in).

The handling time of a sample is from the moment its encoder message is taken from DDS to the
moment its setpoint is published: decode, input gate, Kalman, law, encode and publish, in
this process only (the transport is the ping-pong's, the wake-up the scheduler's). Kept for
the whole run as a histogram of 1 us bins (up to ``MAX_US``; longer ones in the last bin and
in ``max_us``), so its percentiles are exact to the microsecond at any run length.
"""
from __future__ import annotations

import math

import numpy as np

MAX_US = 50_000


class HandlingTimes:
    """Per-sample handling times of one run [us]."""

    def __init__(self) -> None:
        self._bins = [0] * (MAX_US + 1)     # a list: one increment is the sample path's cost
        self.count = 0
        self.max_us = 0

    def note(self, ns: int) -> None:
        """One sample handled in ``ns`` nanoseconds."""
        us = ns // 1000
        self._bins[min(us, MAX_US)] += 1
        self.count += 1
        if us > self.max_us:
            self.max_us = us

    def percentile_us(self, q: float) -> int:
        """The q-th percentile (0-100) [us], -1 before the first sample."""
        if not self.count:
            return -1
        rank = max(1, math.ceil(q / 100.0 * self.count))
        return int(np.searchsorted(np.cumsum(self._bins), rank))

    def values(self) -> dict:
        """The /diagnostics values."""
        return {'handling_p50_us': self.percentile_us(50.0),
                'handling_p99_us': self.percentile_us(99.0),
                'handling_max_us': self.max_us, 'handled': self.count}
