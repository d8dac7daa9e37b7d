"""The friction identification experiment of Section 2.3: what to command, sample by sample.

Pure core, no ROS. Per identified axis (the other axis holds its place with a PD loop):

1. *Constant-velocity strokes.* At each velocity level, in both directions, the axis travels
   from one end of its experiment window to the other on a trapezoidal velocity profile,
   tracked by a PD loop with no model. In the cruise part the mean commanded force is the
   friction at that steady-state velocity: the force-velocity pairs of the paper's figure.
   (With the rig's inertia and viscous friction, an open-loop constant force reaches its
   steady state only after m / a_v, 7.8 s on x, far beyond 1 m of travel; the velocity loop
   makes the steady state inside the travel.)
2. *Constant-DA strokes*, the paper's experiment: from rest at one end, a constant DA level
   until the braking point before the far end (or a time limit), then a PD-tracked stop and a
   hold. Their transients carry the inertia; on y they reach the steady state too.
3. Back to the middle of the window.

Every segment has a fixed length in samples, so the experiment's length is known before it
starts (the run end it tells the hardware). The analysis (``xytable_analysis.identify``) uses
only the commanded setpoints and the encoder positions, as on a real rig.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math

from xytable_contract.codes import (IDENTIFY_PHASE_BRAKE as PHASE_BRAKE,
                                    IDENTIFY_PHASE_CRUISE as PHASE_CRUISE,
                                    IDENTIFY_PHASE_FORCE as PHASE_FORCE,
                                    IDENTIFY_PHASE_HOLD as PHASE_HOLD,
                                    IDENTIFY_PHASE_MOVE as PHASE_MOVE)

from xytable_control.identification_config import AXES, ExperimentConfig


@dataclass(frozen=True)
class Segment:
    """One part of the experiment: ``kind`` move | force | hold of the active axis."""

    axis: int
    kind: str
    samples: int
    target_m: float = 0.0          # move: where to; force: the far end of the window
    velocity_mps: float = 0.0      # move: cruise speed
    force_n: float = 0.0           # force: signed force


def profile_s(distance: float, v: float, a: float) -> float:
    """Duration of a trapezoidal (or triangular) move."""
    if distance <= v * v / a:
        return 2.0 * math.sqrt(distance / a)
    return distance / v + v / a


def plan(cfg: ExperimentConfig) -> list[Segment]:
    """The experiment as segments of fixed length; moves are sized for the worst start."""
    dt = cfg.sample_period_s
    n = lambda s: max(1, int(math.ceil(s / dt)))       # noqa: E731
    hold = n(cfg.hold_s)
    out: list[Segment] = []
    for name in cfg.identify:
        i = AXES.index(name)
        ax = cfg.axes[i]
        lo, hi = ax.window_m
        span = hi - lo
        slow = min(ax.velocity_levels_mps)
        out.append(Segment(i, 'move', n(profile_s(span, slow * 2, ax.accel_mps2)) + hold, lo,
                           slow * 2))
        out.append(Segment(i, 'hold', hold))
        for _ in range(ax.repeats):
            for v in ax.velocity_levels_mps:
                for target in (hi, lo):
                    out.append(Segment(i, 'move', n(profile_s(span, v, ax.accel_mps2)) + hold,
                                       target, v))
        for f in ax.force_levels_n:
            for target, sign in ((hi, 1.0), (lo, -1.0)):
                out.append(Segment(i, 'force', n(ax.force_slot_s), target, force_n=sign * f))
        out.append(Segment(i, 'move', n(profile_s(span, slow * 2, ax.accel_mps2)) + hold,
                           0.5 * (lo + hi), slow * 2))
    return out


def total_samples(cfg: ExperimentConfig) -> int:
    """Length of the experiment [samples]."""
    return sum(s.samples for s in plan(cfg))


@dataclass
class Profile:
    """A trapezoidal move from q0 to q1 starting at sample k0 (or a stop from (q0, v0))."""

    k0: int
    q0: float
    q1: float
    v: float
    a: float
    v0: float = 0.0               # initial speed (a stop: decelerate from v0 at a)

    def __post_init__(self) -> None:
        # the profile's constants, once (at() runs every sample)
        if self.v0:
            self._s = 1.0 if self.v0 > 0 else -1.0
            self._T = abs(self.v0) / self.a            # time to stop
            return
        d = self.q1 - self.q0
        self._s = 1.0 if d >= 0 else -1.0
        dist = abs(d)
        self._vp = min(self.v, math.sqrt(dist * self.a))  # peak speed (triangular if < v)
        self._ta = self._vp / self.a
        self._T = profile_s(dist, self.v, self.a) if dist > 0 else 0.0

    def at(self, t: float) -> tuple[float, float, bool]:
        """Reference position, velocity and whether this is the cruise part, t after k0."""
        s, a, T = self._s, self.a, self._T
        if self.v0:
            tt = min(t, T)
            return self.q0 + self.v0 * tt - 0.5 * s * a * tt * tt, self.v0 - s * a * tt, False
        v, ta = self._vp, self._ta
        if t <= 0:
            return self.q0, 0.0, False
        if t >= T:
            return self.q1, 0.0, False
        if t < ta:
            return self.q0 + s * 0.5 * a * t * t, s * a * t, False
        if t > T - ta:
            r = T - t
            return self.q1 - s * 0.5 * a * r * r, s * a * r, False
        return self.q0 + s * (0.5 * a * ta * ta + v * (t - ta)), s * v, v >= self.v


@dataclass
class IdentOutput:
    """What the experiment commands for the next sample interval."""

    da: tuple[int, int]
    force_n: tuple[float, float]
    position_m: tuple[float, float]
    velocity_mps: tuple[float, float]
    reference_m: tuple[float, float]
    phase: int
    segment: int
    saturated: tuple[bool, bool]
    done: bool


class PlanFeedback:
    """What an experiment core on a plan of segments shares: where each segment starts, the
    axis position from encoder counts, and the filtered velocity of its PD loop."""

    cfg: ExperimentConfig
    segments: list

    def _start_plan(self, segments: list) -> None:
        self.segments = segments
        self._starts, k = [], 0
        for seg in segments:
            self._starts.append(k)
            k += seg.samples
        self.total = k
        self._index = -1
        self._hold = [None, None]          # position each axis holds [m]
        self._profile: Profile | None = None
        self._last_q = [None, None]
        self._v = [0.0, 0.0]

    def position(self, axis: int, counts: int) -> float:
        cal = self.cfg.calibration[axis]
        return cal.encoder_offset_m + cal.encoder_scale_m_per_count * counts

    def _velocity(self, axis: int, q: float, gap: int) -> float:
        """Backward difference over the samples since the last one, low-passed (10 ms)."""
        last = self._last_q[axis]
        self._last_q[axis] = q
        if last is None:
            return 0.0
        dt = self.cfg.sample_period_s * max(gap, 1)
        raw = (q - last) / dt
        alpha = min(1.0, dt / 0.01)
        self._v[axis] += alpha * (raw - self._v[axis])
        return self._v[axis]


@dataclass
class IdentificationCore(PlanFeedback):
    """Runs the plan: ``update(k, counts)`` for encoder sample k returns the setpoint for k+1."""

    cfg: ExperimentConfig
    segments: list[Segment] = field(init=False)

    def __post_init__(self) -> None:
        self.cfg.validate()
        self._start_plan(plan(self.cfg))
        self._braking = False

    def _segment_at(self, k: int) -> int:
        i = max(self._index, 0)
        while i + 1 < len(self.segments) and k >= self._starts[i + 1]:
            i += 1
        return i

    def _enter(self, i: int, k: int, q: tuple[float, float]) -> None:
        self._index = i
        seg = self.segments[i]
        ax = self.cfg.axes[seg.axis]
        self._braking = False
        self._profile = None
        for a in (0, 1):              # an axis holds where it was first seen until it moves
            if self._hold[a] is None:
                self._hold[a] = q[a]
        if seg.kind == 'move':
            self._profile = Profile(k, q[seg.axis], seg.target_m, seg.velocity_mps, ax.accel_mps2)
            self._hold[seg.axis] = seg.target_m
        elif seg.kind == 'hold':
            self._hold[seg.axis] = q[seg.axis]

    def update(self, k: int, counts: tuple[int, int], gap: int = 1) -> IdentOutput:
        """Encoder sample k (``gap``: samples since the previous one) -> command for k+1."""
        cfg = self.cfg
        q = (self.position(0, counts[0]), self.position(1, counts[1]))
        v = (self._velocity(0, q[0], gap), self._velocity(1, q[1], gap))
        if k + 1 >= self.total:
            return IdentOutput((0, 0), (0.0, 0.0), q, v, q, PHASE_HOLD, len(self.segments) - 1,
                               (False, False), True)
        i = self._segment_at(k + 1)          # the command applies over [t_(k+1), t_(k+2))
        if i != self._index:
            self._enter(i, k, q)
        seg = self.segments[i]
        t = (k + 1 - self._starts[i]) * cfg.sample_period_s
        forces, refs, phase = [0.0, 0.0], [0.0, 0.0], PHASE_HOLD
        for a in (0, 1):
            ax = cfg.axes[a]
            qr, vr = self._hold[a], 0.0
            if a == seg.axis and seg.kind == 'move':
                qr, vr, cruise = self._profile.at(t)
                phase = PHASE_CRUISE if cruise else (PHASE_MOVE if vr else PHASE_HOLD)
            elif a == seg.axis and seg.kind == 'force':
                lo, hi = ax.window_m
                sign = 1.0 if seg.force_n > 0 else -1.0
                stop = abs(v[a]) * abs(v[a]) / (2.0 * ax.accel_mps2) + 0.02
                beyond = (q[a] >= seg.target_m - stop) if sign > 0 else (q[a] <= seg.target_m + stop)
                late = t > ax.force_slot_s - 1.0 - cfg.hold_s
                if not self._braking and (beyond or late):
                    self._braking = True
                    self._profile = Profile(k, q[a], q[a], 0.0, ax.accel_mps2, v0=v[a] or 1e-9)
                if not self._braking:
                    forces[a], refs[a], phase = seg.force_n, q[a], PHASE_FORCE
                    continue
                qr, vr, _ = self._profile.at((k + 1 - self._profile.k0) * cfg.sample_period_s)
                self._hold[a] = qr
                phase = PHASE_BRAKE if vr else PHASE_HOLD
            forces[a] = ax.kp_npm * (qr - q[a]) + ax.kd_nspm * (vr - v[a])
            refs[a] = qr
        da, sat = [], []
        for a in (0, 1):
            raw = int(math.floor(forces[a] * cfg.calibration[a].da_gain_counts_per_n + 0.5))
            sat.append(raw < cfg.da_min or raw > cfg.da_max)
            da.append(min(max(raw, cfg.da_min), cfg.da_max))
        return IdentOutput((da[0], da[1]), (forces[0], forces[1]), q, v, (refs[0], refs[1]),
                           phase, i, (sat[0], sat[1]), False)
