"""The rig's wall-clock sample clock: every instant k produces sample k, in order, stamped t_k.

Pure state machine, no ROS; time is passed in (seconds of a monotonic clock). Shared by the
emulator node (realtime mode, and lockstep's real-time coast-down after a watchdog trip) and
the emulated board behind the driver.

Real sampling hardware never skips an instant: its converter samples at t_k = t_0 + k Ts
whatever the host does. An emulator runs on a host that can be late (scheduling, garbage
collection, a busy core), so :meth:`SampleClock.due` returns *every* instant that has passed
since the last call, oldest first; the caller integrates each one with the setpoint latched
for it and publishes each sample (late ones late, never dropped). An instant processed when
the next one had already passed (lateness >= Ts) is an *overrun*; each instant's lateness is
kept for the statistics.

The caller waits for :meth:`next_deadline` (a timer, ``select`` or a spin timeout) and then
calls :meth:`due` with the current time.
"""
from __future__ import annotations

from array import array
from dataclasses import dataclass, field
import math

# Float slack when an instant falls exactly on "now" (t_0 + k Ts is rounded in binary).
_EPS_S = 1e-9


@dataclass
class SampleClock:
    """Instants t_k = t_0 + k Ts on a monotonic wall clock [s]."""

    period_s: float
    t0_s: float = 0.0
    last: int = -1                 # last instant handed out by due() (-1: not started)
    overruns: int = 0              # instants handed out with lateness >= Ts
    max_lateness_s: float = 0.0
    max_lateness_instant: int = -1   # the instant handed out the latest
    lateness_s: array = field(default_factory=lambda: array('d'))   # per instant handed out
    started: bool = False

    def __post_init__(self) -> None:
        if not (self.period_s > 0.0 and math.isfinite(self.period_s)):
            raise ValueError(f'sample period = {self.period_s!r} s; must be a finite value > 0')

    def start(self, now_s: float, instant: int = 0) -> None:
        """Start (or restart) so that ``instant`` is now; it counts as handed out."""
        self.t0_s = now_s - instant * self.period_s
        self.last = instant
        self.started = True

    def time_of(self, instant: int) -> float:
        """t_k of an instant [s]."""
        return self.t0_s + instant * self.period_s

    def next_deadline(self) -> float:
        """When the next instant is due [s]."""
        return self.time_of(self.last + 1)

    def due(self, now_s: float) -> list[int]:
        """Every instant t_k <= now not handed out yet, oldest first (may be empty)."""
        if not self.started:
            return []
        newest = int(math.floor((now_s - self.t0_s) / self.period_s + _EPS_S))
        if newest <= self.last:
            return []
        instants = list(range(self.last + 1, newest + 1))
        for k in instants:
            late = now_s - self.time_of(k)
            self.lateness_s.append(late)
            if late > self.max_lateness_s:
                self.max_lateness_s = late
                self.max_lateness_instant = k
            if late >= self.period_s - _EPS_S:
                self.overruns += 1
        self.last = newest
        return instants

    def lateness_percentiles_s(self, *percentiles: float, window: int | None = None) -> list[float]:
        """Percentiles of the lateness of the instants handed out so far [s] (nan if none)."""
        return percentiles_of(self.lateness_s, *percentiles, window=window)


def percentiles_of(values: array, *percentiles: float, window: int | None = None) -> list[float]:
    """Percentiles of an array('d') without copying it (nan if it is empty); ``window``: of
    the newest entries only (a bounded cost inside a sample loop)."""
    if len(values) == 0:
        return [math.nan for _ in percentiles]
    import numpy as np
    data = np.frombuffer(values, dtype=np.float64)
    if window is not None:
        data = data[-window:]
    return [float(v) for v in np.percentile(data, percentiles)]


def warm_up() -> None:
    """Run the statistics once before sampling: numpy's first percentile costs ~7 ms (lazy
    imports), which inside the sample loop was a 10 ms stall 0.4 s into every realtime run."""
    percentiles_of(array('d', [0.0, 1.0]), 50.0, 99.0, window=1)
