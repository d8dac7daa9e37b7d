"""Motion safety of the controller, as a servo drive has it (pure, no ROS).

Two checks per sample on the measured (encoder) position, each a latched trip:

* following error: |q_d(t_k) - q(t_k)| above ``following_error_m`` on an axis;
* soft travel limits: q(t_k) outside [``travel_min_m``, ``travel_max_m``] on an axis (the
  trajectory's extent plus a margin; the table's end stops in the hardware are the hard limit
  beyond them).

After a trip the controller commands zero current once and then stops commanding, so that the
hardware's watchdog latches its fault as well (encoder status FAULT): the trip holds until the
controller is restarted, as a drive's fault holds until it is reset.

A re-entry after zero current (rejoin.py) may start where the table coasted to, outside the
soft limits: as a drive lets an axis move back out of a soft limit, :meth:`allow_return` widens
the limits to include where the table stands (plus a margin) until the re-entry is over; the
end stops in the hardware are the hard limit throughout.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
import math

RETURN_MARGIN_M = 0.01       # allow_return: the table may stray this far beyond where it stood


@dataclass
class MotionSafety:
    """Following-error and soft-travel-limit trips per axis (a limit of 0 disables a check)."""

    following_error_m: tuple[float, float]
    travel_min_m: tuple[float, float]
    travel_max_m: tuple[float, float]
    trip: str = ''
    tripped_at: int = -1
    allowed_until: int = -1                           # allow_return: up to this sample
    allowed_min: tuple = (math.inf, math.inf)
    allowed_max: tuple = (-math.inf, -math.inf)

    def __post_init__(self) -> None:
        for axis, name in enumerate('xy'):
            if self.following_error_m[axis] < 0.0:
                raise ValueError(f'safety.following_error_m[{axis}] = '
                                 f'{self.following_error_m[axis]} m; must be >= 0 (0: off)')
            if not self.travel_min_m[axis] < self.travel_max_m[axis]:
                raise ValueError(f'safety travel limits of {name}: min {self.travel_min_m[axis]} '
                                 f'm must be below max {self.travel_max_m[axis]} m')

    def retuned(self, **limits) -> 'MotionSafety':
        """The same safety with new limits (``following_error_m``, ``travel_min_m``,
        ``travel_max_m``: [x, y] each), checked; a trip already latched stays latched."""
        for name, value in limits.items():
            if len(value) != 2:
                raise ValueError(f'safety.{name} = {list(value)!r} needs 2 values [x, y] (m)')
        return replace(self, **{n: tuple(float(v) for v in value) for n, value in limits.items()})

    def allow_return(self, until_sample: int, position_m) -> None:
        """Until ``until_sample`` the soft limits include ``position_m`` +- RETURN_MARGIN_M."""
        self.allowed_until = until_sample
        self.allowed_min = tuple(q - RETURN_MARGIN_M for q in position_m)
        self.allowed_max = tuple(q + RETURN_MARGIN_M for q in position_m)

    def check(self, sample: int, measured_m, desired_m=None) -> str:
        """The trip reason ('' while none): latched at the first violation."""
        if self.trip:
            return self.trip
        for axis, name in enumerate('xy'):
            q = measured_m[axis]
            lo, hi = self.travel_min_m[axis], self.travel_max_m[axis]
            if sample < self.allowed_until:
                lo, hi = min(lo, self.allowed_min[axis]), max(hi, self.allowed_max[axis])
            if not lo <= q <= hi:
                self.trip = (f'travel limit: {name} = {q:.4f} m outside the soft limits '
                             f'[{lo:g}, {hi:g}] m at sample {sample}')
                break
            limit = self.following_error_m[axis]
            if desired_m is not None and limit > 0.0 and abs(desired_m[axis] - q) > limit:
                self.trip = (f'following error: {name} = {1e3 * (desired_m[axis] - q):.1f} mm '
                             f'exceeds {1e3 * limit:g} mm at sample {sample}')
                break
        if self.trip:
            self.tripped_at = sample
        return self.trip
