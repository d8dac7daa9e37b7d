"""The reference the controller holds ahead of the encoder (pure: no ROS): the samples the
trajectory node streamed, keyed by sample index, the run's length, and when to ask for more."""
from __future__ import annotations

REQUEST_EVERY = 25     # encoder samples between two requests for more reference


class ReferenceBuffer:
    """Reference samples k -> (position, velocity, acceleration, phase, cycle), or None where
    the trajectory sent a non-finite value (counted in ``bad``)."""

    def __init__(self, horizon_samples: int) -> None:
        self.horizon = int(horizon_samples)
        self.refs: dict = {}
        self.total: int | None = None     # the run's length [samples], once the first chunk came
        self.bad = 0
        self._floor = 0                   # nothing buffered below this sample
        self._next_request = 0            # the encoder sample at which to ask for more

    def __len__(self) -> int:
        return len(self.refs)

    def add(self, total: int, samples, last: int) -> bool:
        """A chunk (the run's length, [(sample, reference or None)]) arrived; samples not after
        ``last`` (already acted on) are dropped. True if the run's length is new."""
        new = total != self.total
        self.total = total
        for k, ref in samples:
            if ref is None:
                self.bad += 1
            if k > last:
                self.refs[k] = ref
        return new

    def final(self, k: int) -> bool:
        """Sample k is the run's last (its setpoint has no reference of its own)."""
        return self.total is not None and k + 1 >= self.total

    def ready(self, k: int) -> bool:
        """What sample k needs is here (the reference for k + 1, or k is the last)."""
        return (k + 1) in self.refs or self.final(k)

    def next_for(self, k: int):
        """The reference for k + 1 (for the last sample: its own), or None."""
        ref = self.refs.get(k + 1)
        if ref is None and self.final(k):
            ref = self.refs.get(k)
        return ref

    def take(self, k: int):
        """The reference of sample k itself, dropped with everything before it."""
        ref = self.refs.pop(k, None)
        while self._floor < k:
            self.refs.pop(self._floor, None)
            self._floor += 1
        return ref

    def request(self, k: int) -> int | None:
        """At encoder sample k: the sample to ask the trajectory for (every REQUEST_EVERY
        samples, ``horizon`` ahead), or None."""
        if k < self._next_request:
            return None
        self._next_request = k + REQUEST_EVERY
        return k + self.horizon
