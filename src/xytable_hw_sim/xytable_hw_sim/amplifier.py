"""The amplifier input stage of the rig: setpoint latching, validation and the watchdog.

Pure logic, no ROS. The hardware contract it implements (see README, "Hardware contract"):

* A setpoint names the sample instant from which it applies. At each sample instant k the
  stage latches the newest accepted setpoint with ``sample <= k``. One with ``sample == k`` is
  on time; one with ``sample < k`` arrived after its instant and is applied now, from the next
  instant after its arrival, and counted *late*. With none, the previous value is held and the
  instant is counted *missing*.
* Rejected and counted, never applied: setpoints for an instant already latched (*stale*, which
  covers duplicates and out-of-order arrivals), for an instant more than ``max_lead`` samples
  ahead (*wrong sample*), and codes outside the converter's word (|code| > ``word_limit``:
  garbage). Codes inside the word but outside the converter range are saturated by the plant.
* Arrival time (realtime): a setpoint may carry the wall time it arrived at the rig, and a
  latch may carry the wall time of its instant. The latch then takes only setpoints that had
  arrived by that time, as the hardware register would have: a host that processes an instant
  late does not turn a late setpoint into an on-time one.
* Watchdog: when no valid setpoint has been accepted for ``timeout_samples`` sample periods, the
  stage latches a fault and outputs zero current until :meth:`rearm` is called. The longest
  count it reached (``silence_max``, 1 when every setpoint comes on time) and the instant are
  kept: how close a run came to a trip, and where to look in its bag.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math


@dataclass
class AmplifierCounters:
    """Event counters reported on /diagnostics."""

    samples: int = 0
    on_time: int = 0
    late: int = 0
    missing: int = 0
    rejected_stale: int = 0
    rejected_wrong_sample: int = 0
    rejected_range: int = 0
    rejected_faulted: int = 0
    faults: int = 0

    @property
    def rejected(self) -> int:
        """All rejected setpoints."""
        return (self.rejected_stale + self.rejected_wrong_sample + self.rejected_range
                + self.rejected_faulted)


@dataclass
class AmplifierStage:
    """Latches, validates and guards the DA setpoints of both axes."""

    timeout_samples: int
    word_limit: int = 32767
    max_lead: int = 2
    counters: AmplifierCounters = field(default_factory=AmplifierCounters)
    fault: bool = False
    fault_reason: str = ''
    applied: tuple[int, int] = (0, 0)
    _pending: dict[int, tuple[int, int, float]] = field(default_factory=dict)
    _applied_sample: int = -1         # `sample` of the setpoint being applied
    _last_valid_instant: int = 0      # instant at (or before) which the last valid setpoint came
    silence_max: int = 0              # the longest the watchdog counted [samples]; 1 is on time
    silence_max_at: int = -1          # the instant it was counted at

    def __post_init__(self) -> None:
        if self.timeout_samples < 1:
            raise ValueError(f'setpoint timeout = {self.timeout_samples} samples; must be >= 1 sample')

    def offer(self, sample: int, x_da: int, y_da: int, now_instant: int,
              arrival_s: float = -math.inf) -> str:
        """Offer a received setpoint; return 'accepted' or the reason it was rejected.

        ``now_instant`` is the last sample instant that has passed (its setpoint is latched);
        ``arrival_s`` the wall time the setpoint reached the rig (default: long ago).
        """
        if self.fault:
            self.counters.rejected_faulted += 1
            return 'faulted'
        if abs(x_da) > self.word_limit or abs(y_da) > self.word_limit:
            self.counters.rejected_range += 1
            return 'range'
        if sample <= self._applied_sample or sample in self._pending:
            self.counters.rejected_stale += 1   # duplicate, out of order, or superseded
            return 'stale'
        if sample > now_instant + self.max_lead:
            self.counters.rejected_wrong_sample += 1
            return 'wrong_sample'
        self._pending[sample] = (int(x_da), int(y_da), arrival_s)
        self._last_valid_instant = max(self._last_valid_instant, now_instant)
        return 'accepted'

    def latch(self, instant: int, at_s: float = math.inf,
              answerable: bool = True) -> tuple[int, int]:
        """Latch the setpoint applied from sample instant ``instant`` on; return (x_da, y_da).

        ``at_s`` is the wall time of the instant: setpoints that arrived later wait for the
        next latch (default: every setpoint received so far counts). ``answerable`` False:
        the sample this instant's setpoint answers went out only after the instant (the
        emulating host stalled and is catching up), so no setpoint could have come in time;
        the setpoint still counts as missing, but the watchdog does not hold the instant
        against the controller (it restarts from here).
        """
        self.counters.samples += 1
        if not answerable:
            self._last_valid_instant = max(self._last_valid_instant, instant)
        if not self.fault:
            silence = instant - self._last_valid_instant
            if silence > self.silence_max:
                self.silence_max, self.silence_max_at = silence, instant
            if silence > self.timeout_samples:
                self.trip(f'no valid setpoint for {silence} samples '
                          f'(timeout {self.timeout_samples})')
        if self.fault:
            self._pending.clear()
            self.applied = (0, 0)
            return self.applied
        due = [k for k, v in self._pending.items() if k <= instant and v[2] <= at_s]
        if not due:
            if instant > 0:
                self.counters.missing += 1
            return self.applied
        newest = max(due)
        self.applied = self._pending[newest][:2]
        self._applied_sample = newest
        if newest == instant:
            self.counters.on_time += 1
        else:
            self.counters.late += 1
        for k in due:
            del self._pending[k]
        return self.applied

    def trip(self, reason: str) -> None:
        """Latch a fault: zero current until re-armed."""
        if not self.fault:
            self.counters.faults += 1
            self.fault_reason = reason      # the first cause is kept until re-armed
        self.fault = True
        self.applied = (0, 0)
        self._pending.clear()

    def rearm(self, instant: int) -> None:
        """Clear a latched fault; the watchdog restarts from ``instant``."""
        self.fault = False
        self.fault_reason = ''
        self._last_valid_instant = instant
