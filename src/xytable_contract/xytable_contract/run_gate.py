"""The hardware side's run protocol, shared by the emulator and the driver (pure: time is passed
in, no rclpy): when sampling starts, how the recorder paces a lockstep run, where the run ends
and when the hardware may exit. A drop-in for the emulator behaves the same here.

- Start: once the graph is ready (the node checks its subscribers and publishers) and the
  recorder, if one paces the run, has said it is ready, for ``SETTLE_S`` on end (so that the
  reverse matches complete too); no start within ``start_timeout_s`` of creation is a failure.
- Recorder pacing (lockstep, ``lag_limit`` > 0): the hardware does not step more than
  ``lag_limit`` samples ahead of the last sample the recorder reported written; a recorder
  silent for ``recorder_timeout_s`` while holding the run is given up on (pacing off, reported).
- Run end: the sooner of the hardware's own cap (``max_samples``, 0 = none) and the run length
  the controller said on ``table/run_end`` (xytable_contract.topics.run_length).
- Exit: ``linger_s`` after the last sample, and not before the recorder has that sample in its
  bag (bounded by ``RECORDER_END_WAIT_S``).
"""
from __future__ import annotations

from xytable_contract.topics import run_end_reason, run_length

SETTLE_S = 0.3               # the graph stays ready this long before sampling starts [s]
RECORDER_END_WAIT_S = 10.0   # at most this long for the recorder's last sample at the end [s]


class RunGate:
    """Start, pacing, end and exit of one run on the hardware side."""

    def __init__(self, *, max_samples: int, lag_limit: int, recorder_timeout_s: float,
                 start_timeout_s: float, created_s: float) -> None:
        self.cap = int(max_samples)
        self.end = self.cap                # the sample the run finishes at (0: none yet)
        self.lag_limit = int(lag_limit)
        self.recorder_timeout_s = float(recorder_timeout_s)
        self.start_timeout_s = float(start_timeout_s)
        self.created_s = created_s
        self.recorded = -1                 # last sample the recorder reported written
        self.holds = 0                     # times the run waited for the recorder
        self._ready_since: float | None = None
        self._recorder_wait_since: float | None = None
        self._exit_at: float | None = None
        self._recorder_deadline: float | None = None

    # ------------------------------------------------------------------------------ start
    @property
    def recorder_ready(self) -> bool:
        """No recorder paces the run, or it has reported that it is ready."""
        return not self.lag_limit or self.recorded >= 0

    @property
    def settling(self) -> bool:
        """Ready, and waiting SETTLE_S before the start."""
        return self._ready_since is not None

    def start_check(self, now: float, graph_ready: bool) -> str:
        """'start', 'wait' or 'timeout' (no start within start_timeout_s)."""
        if graph_ready and self.recorder_ready:
            if self._ready_since is None:
                self._ready_since = now
            return 'start' if now - self._ready_since > SETTLE_S else 'wait'
        self._ready_since = None
        return 'timeout' if now - self.created_s > self.start_timeout_s else 'wait'

    # --------------------------------------------------------------------------- run end
    def set_run_end(self, said: int) -> bool:
        """The controller said the run's length; True if the end moved."""
        end = run_length(self.cap, int(said))
        if end == self.end:
            return False
        self.end = end
        return True

    def ends_at(self, k: int) -> bool:
        """Sample k is the run's last."""
        return bool(self.end) and k >= self.end

    def end_reason(self) -> str:
        return run_end_reason(self.end, self.cap)

    # -------------------------------------------------------------------- recorder pacing
    def progress(self, written: int) -> None:
        self.recorded = max(self.recorded, int(written))

    def recorder_holds(self, k: int, now: float) -> bool:
        """Lockstep: the recorder is too far behind sample k to step on (and since when)."""
        if self.lag_limit and k - self.recorded > self.lag_limit:
            if self._recorder_wait_since is None:
                self._recorder_wait_since = now
                self.holds += 1
            return True
        self._recorder_wait_since = None
        return False

    @property
    def holding(self) -> bool:
        """The run is waiting for the recorder."""
        return self._recorder_wait_since is not None

    def recorder_given_up(self, now: float) -> bool:
        """True once when a holding recorder has been silent for recorder_timeout_s: pacing
        is switched off and the run goes on without it."""
        if self._recorder_wait_since is None or \
                now - self._recorder_wait_since <= self.recorder_timeout_s:
            return False
        self.lag_limit = 0
        self._recorder_wait_since = None
        return True

    # ------------------------------------------------------------------------------ exit
    def finish(self, now: float, linger_s: float) -> None:
        """The last sample is out: exit after linger_s, and once a reporting recorder has it."""
        self._exit_at = now + linger_s
        self._recorder_deadline = (now + min(self.recorder_timeout_s, RECORDER_END_WAIT_S)
                                   if self.recorded >= 0 else None)

    @property
    def finished(self) -> bool:
        return self._exit_at is not None

    def exit_check(self, now: float, last: int) -> str:
        """After finish(): 'stay', 'exit' or 'exit-lagging' (the recorder had not reported the
        last sample ``last`` by the deadline)."""
        lagging = self._recorder_deadline is not None and self.recorded < last
        if now < self._exit_at or (lagging and now < self._recorder_deadline):
            return 'stay'
        return 'exit-lagging' if lagging else 'exit'
