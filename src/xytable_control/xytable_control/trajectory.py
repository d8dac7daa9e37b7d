"""The reference trajectory of eq. (8) with a smooth run-in, a run-out and a final hold.

Pure core, no ROS. Eq. (8)::

    x_d = a - R_d cos(psi),  y_d = b - R_d cos(psi + psi_0),  psi = omega_d t

psi_0 = pi/2 gives a circle, other values an ellipse, 0 or pi a straight (diagonal) line.

Time law. The rig starts at rest, so psi(t) does not start at full speed: during the run-in
(duration T_r) the angular speed rises as dpsi/dt = omega_d S(tau / T_r) with the quintic
smooth step S(u) = 10u^3 - 15u^4 + 6u^5 (S, S' and S'' continuous), which gives continuous
position, velocity, acceleration and jerk. The run-in ends exactly at psi = 0 on the path, so
the path cycles are exactly eq. (8) from t = 0 of the path. After ``cycles`` cycles the same
smooth step runs the speed down to zero, and the end point is held at rest.

Sample k of the reference is at t_k = k Ts from the start of the run; ``start_hold_s`` of rest
come first, so a controller that starts a little late still sees the table at rest.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

from xytable_contract.codes import (REFERENCE_HOLD as PHASE_HOLD, REFERENCE_PATH as PHASE_PATH,
                                    REFERENCE_RUN_IN as PHASE_RUN_IN)


@dataclass(frozen=True)
class TrajectoryParams:
    """Constants of eq. (8) and of the time law (SI units)."""

    center_x_m: float = 0.8                        # a [m]
    center_y_m: float = 0.8                        # b [m]
    radius_m: float = 0.2                          # R_d [m]
    omega_rad_s: float = 4.0 * math.pi / 3.5       # omega_d [rad/s]
    psi0_rad: float = math.pi / 2.0                # psi_0 [rad]: circle
    cycle_s: float = 3.5                           # duration of one cycle [s] (two circles)
    cycles: int = 4                                # number of cycles on the path
    run_in_s: float = 1.0                          # run-in (and run-out) duration [s]
    start_hold_s: float = 0.25                     # rest before the run-in [s]
    end_hold_s: float = 0.5                        # rest after the run-out [s]

    def validate(self) -> None:
        """Raise ValueError naming the first out-of-range constant."""
        checks = [
            ('radius_m', 0.0 < self.radius_m <= 0.5, '(0, 0.5] m (working area 1 x 1 m)'),
            ('omega_rad_s', 0.0 < self.omega_rad_s <= 50.0, '(0, 50] rad/s'),
            ('cycle_s', 0.0 < self.cycle_s <= 600.0, '(0, 600] s'),
            ('cycles', 1 <= self.cycles <= 1000, '1 .. 1000'),
            ('run_in_s', 0.05 <= self.run_in_s <= 60.0, '[0.05, 60] s'),
            ('start_hold_s', 0.0 <= self.start_hold_s <= 60.0, '[0, 60] s'),
            ('end_hold_s', 0.0 <= self.end_hold_s <= 60.0, '[0, 60] s'),
            ('center_x_m', 0.0 <= self.center_x_m <= 2.0, '[0, 2] m'),
            ('center_y_m', 0.0 <= self.center_y_m <= 2.0, '[0, 2] m'),
            ('psi0_rad', -2 * math.pi <= self.psi0_rad <= 2 * math.pi, '[-2 pi, 2 pi] rad'),
        ]
        for name, ok, allowed in checks:
            if not ok:
                raise ValueError(f'trajectory parameter {name} = {getattr(self, name)!r} is out '
                                 f'of range; allowed: {allowed}')

    @property
    def path_start_s(self) -> float:
        """Time at which the path (cycle 1, psi = 0) begins [s]."""
        return self.start_hold_s + self.run_in_s

    @property
    def path_end_s(self) -> float:
        """Time at which the last cycle ends and the run-out begins [s]."""
        return self.path_start_s + self.cycles * self.cycle_s

    @property
    def duration_s(self) -> float:
        """Total duration: hold, run-in, cycles, run-out, hold [s]."""
        return self.path_end_s + self.run_in_s + self.end_hold_s


def _smooth(u: float) -> tuple[float, float, float]:
    """Quintic smooth step: S, its integral from 0, and dS/du, for u in [0, 1]."""
    u = min(max(u, 0.0), 1.0)
    s = u * u * u * (10.0 + u * (-15.0 + 6.0 * u))
    integral = u ** 4 * (2.5 + u * (-3.0 + u))            # int_0^u S = 5/2 u^4 - 3 u^5 + u^6
    ds = 30.0 * u * u * (1.0 - u) * (1.0 - u)
    return s, integral, ds


@dataclass(frozen=True)
class ReferencePoint:
    """The reference at one instant (SI units)."""

    position: tuple[float, float]
    velocity: tuple[float, float]
    acceleration: tuple[float, float]
    phase: int
    cycle: int


def angle_law(p: TrajectoryParams, t: float) -> tuple[float, float, float, int, int]:
    """Return psi, dpsi/dt, d2psi/dt2, phase and cycle at time t [s] from the start."""
    w, tr = p.omega_rad_s, p.run_in_s
    t_path = t - p.path_start_s
    if t_path < -tr:                                          # initial hold
        return -0.5 * w * tr, 0.0, 0.0, PHASE_RUN_IN, 0
    if t_path < 0.0:                                          # run-in, ends at psi = 0
        u = (t_path + tr) / tr
        s, integ, ds = _smooth(u)
        return w * tr * (integ - 0.5), w * s, w * ds / tr, PHASE_RUN_IN, 0
    t_cycles = p.cycles * p.cycle_s
    if t_path < t_cycles:                                     # eq. (8)
        cycle = min(int(t_path // p.cycle_s) + 1, p.cycles)
        return w * t_path, w, 0.0, PHASE_PATH, cycle
    psi_end = w * t_cycles
    t_out = t_path - t_cycles
    if t_out < tr:                                            # run-out: S mirrored
        u = t_out / tr
        s, integ, ds = _smooth(1.0 - u)
        # psi = psi_end + w tr int_0^u S(1 - v) dv = psi_end + w tr (1/2 - int_0^(1-u) S)
        return psi_end + w * tr * (0.5 - integ), w * s, -w * ds / tr, PHASE_HOLD, p.cycles
    return psi_end + 0.5 * w * tr, 0.0, 0.0, PHASE_HOLD, p.cycles


def reference_at(p: TrajectoryParams, t: float) -> ReferencePoint:
    """The reference (position, velocity, acceleration) at time t [s] from the start."""
    psi, dpsi, ddpsi, phase, cycle = angle_law(p, t)
    r = p.radius_m
    out = []
    for center, offset in ((p.center_x_m, 0.0), (p.center_y_m, p.psi0_rad)):
        ang = psi + offset
        c, s = math.cos(ang), math.sin(ang)
        # q = center - R cos(ang); dq = R sin(ang) dpsi; ddq = R cos(ang) dpsi^2 + R sin(ang) ddpsi
        out.append((center - r * c, r * s * dpsi, r * c * dpsi * dpsi + r * s * ddpsi))
    (x, vx, ax), (y, vy, ay) = out
    return ReferencePoint((x, y), (vx, vy), (ax, ay), phase, cycle)


def total_samples(p: TrajectoryParams, sample_period_s: float) -> int:
    """Number of samples k = 0 .. N-1 that cover the whole trajectory."""
    return int(math.floor(p.duration_s / sample_period_s + 1e-9)) + 1


def start_position(p: TrajectoryParams) -> tuple[float, float]:
    """The rest position at t = 0 (where the rig should start) [m]."""
    return reference_at(p, 0.0).position


def extent(p: TrajectoryParams, sample_period_s: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """(min, max) of the desired position over the whole trajectory, per axis [m]."""
    n = total_samples(p, sample_period_s)
    xs, ys = zip(*(reference_at(p, k * sample_period_s).position for k in range(n)))
    return (min(xs), min(ys)), (max(xs), max(ys))
