"""Bumpless re-entry after the hardware held zero current (pure, no ROS).

After a latched fault and its reset (deactivate -> activate of the hardware), or after the
hardware was deactivated, the table stands (or coasts) where it stopped while the reference
has gone on. Commanding the reference at once would be a step of centimetres: the following
error trips, or the amplifiers saturate. As a drive's "bumpless transfer" does, the controller
instead tracks a reference that starts at the table and blends into the task's:

    q_d'(t) = p0 + s(tau) (q_d(t) - p0) + w0 T h(tau),        tau = (t - t0) / T in [0, 1]

with p0 and w0 the table's position and velocity at t0 (the controller's estimates), the
smooth step s = 10 tau^3 - 15 tau^4 + 6 tau^5 (s(0) = 0, s(1) = 1, slope and curvature 0 at
both ends) and h = tau - 6 tau^3 + 8 tau^4 - 3 tau^5 (h'(0) = 1; value, slope and curvature 0
at both ends otherwise). The blended reference starts at the table's position and velocity
with no acceleration and joins the task's reference with continuous position, velocity and
acceleration at t0 + T. For a table at rest it stays between where the table stands and the
task's reference on each axis, so it never leaves the region they span. Its velocity and
acceleration are differentiated analytically, so the control law's feed-forward stays
consistent:

    dq_d'  = s' / T (q_d - p0) + s dq_d + w0 h'
    ddq_d' = s'' / T^2 (q_d - p0) + 2 s' / T dq_d + s ddq_d + w0 h'' / T

T is the shortest time, at least ``min_duration_s``, for which the first two terms of ddq_d'
stay within ``acceleration_mps2`` on each axis for the offset e0 = p0 - q_d(t0) and the
reference's speed at t0: S2 |e0| / T^2 + 2 S1 |dq_d(t0)| / T <= a, with S1 = max s' = 15/8 and
S2 = max|s''| = 10 / sqrt(3) (the reference's own acceleration comes on top, faded in by s).
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math

S1 = 15.0 / 8.0                   # max s' (at tau = 1/2)
S2 = 10.0 / math.sqrt(3.0)        # max |s''| (at tau = 1/2 -+ sqrt(3)/6)


def _s(tau: float) -> tuple[float, float, float]:
    """(s, s', s'') of the smooth step at tau (d/dtau)."""
    t2 = tau * tau
    t3 = t2 * tau
    return (10.0 * t3 - 15.0 * t3 * tau + 6.0 * t3 * t2,
            30.0 * t2 - 60.0 * t3 + 30.0 * t2 * t2,
            60.0 * tau - 180.0 * t2 + 120.0 * t3)


def _h(tau: float) -> tuple[float, float, float]:
    """(h, h', h'') of the velocity blend at tau (d/dtau)."""
    t2 = tau * tau
    t3 = t2 * tau
    return (tau - 6.0 * t3 + 8.0 * t3 * tau - 3.0 * t3 * t2,
            1.0 - 18.0 * t2 + 32.0 * t3 - 15.0 * t2 * t2,
            -36.0 * tau + 96.0 * t2 - 60.0 * t3)


@dataclass
class Rejoin:
    """One re-entry at a time, in samples of ``dt``."""

    min_duration_s: float
    acceleration_mps2: float
    dt: float
    k0: int = -1                                  # the sample it started at (-1: none)
    p0: tuple = (0.0, 0.0)                        # the table's position at k0 [m]
    w0: tuple = (0.0, 0.0)                        # the table's velocity at k0 [m/s]
    e0: tuple = (0.0, 0.0)                        # p0 - the reference's position at k0 [m]
    duration_s: float = 0.0                       # T of the current re-entry
    started: list = field(default_factory=list)   # every sample a re-entry started at

    def __post_init__(self) -> None:
        if not self.min_duration_s > 0.0:
            raise ValueError(f'rejoin_time_s = {self.min_duration_s}: must be > 0 s')
        if not self.acceleration_mps2 > 0.0:
            raise ValueError(f'rejoin_acceleration_mps2 = {self.acceleration_mps2}: must be '
                             '> 0 m/s^2')
        self._n = 0

    def start(self, k0: int, position_m, velocity_mps, ref) -> None:
        """Re-enter at sample ``k0`` from the table's state (the controller's estimates) onto
        the reference ``ref`` (position, velocity, acceleration, ...) of that sample."""
        self.k0 = k0
        self.p0 = tuple(float(q) for q in position_m)
        self.w0 = tuple(float(v) for v in velocity_mps)
        self.e0 = tuple(q - float(r) for q, r in zip(self.p0, ref[0]))
        a = self.acceleration_mps2
        t = self.min_duration_s
        for e, v in zip(self.e0, ref[1]):
            # the root of a T^2 - 2 S1 |v| T - S2 |e| = 0
            b = 2.0 * S1 * abs(float(v))
            t = max(t, (b + math.sqrt(b * b + 4.0 * a * S2 * abs(e))) / (2.0 * a))
        self._n = max(1, int(math.ceil(t / self.dt - 1e-9)))
        self.duration_s = self._n * self.dt
        self.started.append(k0)

    @property
    def samples(self) -> int:
        """How many samples the current re-entry lasts."""
        return self._n

    def active(self, k: int) -> bool:
        return 0 <= self.k0 <= k < self.k0 + self._n

    def apply(self, k: int, ref):
        """The reference of sample ``k`` (position, velocity, acceleration, ...) blended;
        ``ref`` itself outside the re-entry."""
        if ref is None or not self.active(k):
            return ref
        T = self.duration_s
        tau = (k - self.k0) / self._n
        s, ds, dds = _s(tau)
        h, dh, ddh = _h(tau)
        pos, vel, acc = list(ref[0]), list(ref[1]), list(ref[2])
        for i, (p0, w0) in enumerate(zip(self.p0, self.w0)):
            d = pos[i] - p0
            pos[i], vel[i], acc[i] = (p0 + s * d + w0 * T * h,
                                      ds / T * d + s * vel[i] + w0 * dh,
                                      dds / (T * T) * d + 2.0 * ds / T * vel[i] + s * acc[i]
                                      + w0 * ddh / T)
        return (pos, vel, acc, *ref[3:])
