"""The frequency-response experiment of a rig's onboarding: what to command, sample by sample.

Pure core, no ROS; the same interface as :class:`identification.IdentificationCore` (the
identification node runs either). Per measured axis (the other holds its place):

1. Back to the lower end of the window.
2. ``strokes`` constant-velocity strokes from end to end, alternating in direction, on a
   trapezoidal velocity profile tracked by a model-free PD loop. During each cruise a
   multisine force r(t) is added to the PD output at the DA input. The cruise keeps the
   velocity, and so the friction, of one sign, so the friction is a constant force there, not
   a nonlinearity the measurement would see.
3. Back to the middle.

The multisine has one period of ``period_s`` (N samples). Its lines are every
``line_spacing_hz`` from ``f_min_hz`` to ``f_max_hz``. Their amplitudes rise with frequency
(a_l ~ sqrt(f_l): the position response of an inertia falls with f^2) above ``flat_below_hz``
and are flat below it (against the torque ripple there, while the velocity they add stays well
below the stroke's), scaled to ``excitation_rms_n``; Schroeder's phases (a low crest factor). It starts with each cruise: :func:`excitation` gives it,
sample by sample, for the analysis, which needs nothing but the experiment's parameters (the
bag's record of them).

Every segment has a fixed length, so the experiment's length in samples is known before it
starts (the run end the hardware is told).
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math

from xytable_contract.codes import (IDENTIFY_PHASE_CRUISE as PHASE_CRUISE, IDENTIFY_PHASE_HOLD
                                    as PHASE_HOLD, IDENTIFY_PHASE_MOVE as PHASE_MOVE)
from xytable_control.controller_config import AxisCalibration
from xytable_control.identification import IdentOutput, PlanFeedback, Profile, profile_s

AXES = ('x', 'y')


@dataclass(frozen=True)
class FrfAxis:
    """The experiment of one axis (SI)."""

    window_m: tuple[float, float]      # the strokes stay within [lo, hi] [m]
    velocity_mps: float                # cruise speed of the strokes
    accel_mps2: float                  # their acceleration
    excitation_rms_n: float            # RMS of the multisine force
    strokes: int                       # number of strokes (alternating direction)
    kp_npm: float                      # PD of the position loop [N/m]
    kd_nspm: float                     # [N s/m]

    def validate(self, name: str) -> None:
        lo, hi = self.window_m
        if not hi - lo > 0.1:
            raise ValueError(f'frf.{name}: window [{lo:g}, {hi:g}] m is shorter than 0.1 m')
        for key in ('velocity_mps', 'accel_mps2', 'excitation_rms_n', 'kp_npm'):
            if not getattr(self, key) > 0:
                raise ValueError(f'frf.{name}.{key} must be > 0')
        if self.kd_nspm < 0 or self.strokes < 1:
            raise ValueError(f'frf.{name}: kd_nspm must be >= 0 and strokes >= 1')


@dataclass(frozen=True)
class FrfConfig:
    """The whole experiment."""

    sample_period_s: float
    calibration: tuple[AxisCalibration, AxisCalibration]
    axes: tuple[FrfAxis, FrfAxis]
    measure: tuple[str, ...] = ('y',)  # which axes, in order
    period_s: float = 2.0              # the multisine's period [s]
    f_min_hz: float = 1.0
    f_max_hz: float = 60.0
    line_spacing_hz: float = 1.0       # the lines' spacing: a multiple of 1 / period_s [Hz]
    flat_below_hz: float = 10.0        # the lines below have the amplitude of this frequency
    settle_s: float = 0.5              # the start of each cruise the analysis leaves out [s]
    hold_s: float = 0.4
    da_min: int = -2048
    da_max: int = 2047

    @property
    def period_samples(self) -> int:
        return int(round(self.period_s / self.sample_period_s))

    def lines(self) -> list[int]:
        """The multisine's lines, as DFT bins of one period (every ``line_spacing_hz``: the
        bins between carry no excitation, so each line gets more of it)."""
        n = self.period_samples
        step = max(1, int(round(self.line_spacing_hz * self.period_s)))
        lo = max(1, int(math.ceil(self.f_min_hz * self.period_s - 1e-9)))
        hi = min(n // 2 - 1, int(math.floor(self.f_max_hz * self.period_s + 1e-9)))
        return list(range(lo, hi + 1, step))

    def validate(self) -> None:
        if not self.measure or any(a not in AXES for a in self.measure):
            raise ValueError(f'frf axes {self.measure!r}: allowed x, y or both')
        for name, ax in zip(AXES, self.axes):
            ax.validate(name)
        nyquist = 0.5 / self.sample_period_s
        if not 0 < self.f_min_hz < self.f_max_hz < nyquist:
            raise ValueError(f'frf band [{self.f_min_hz:g}, {self.f_max_hz:g}] Hz must lie in '
                             f'(0, {nyquist:g}) Hz (below the Nyquist frequency)')
        if len(self.lines()) < 3:
            raise ValueError(f'frf: period_s {self.period_s:g} s gives fewer than 3 lines in '
                             f'[{self.f_min_hz:g}, {self.f_max_hz:g}] Hz; make it longer')
        for name, ax in zip(AXES, self.axes):
            cruise = (ax.window_m[1] - ax.window_m[0]) / ax.velocity_mps \
                - ax.velocity_mps / ax.accel_mps2
            if name in self.measure and cruise < self.settle_s + self.period_s:
                raise ValueError(f'frf.{name}: a cruise of {cruise:.2f} s is shorter than '
                                 f'settle_s + one {self.period_s:g} s period; lower '
                                 'velocity_mps or period_s, or widen the window')


def multisine(cfg: FrfConfig, axis: int) -> list[float]:
    """One period of the axis' excitation force [N] (N samples)."""
    n = cfg.period_samples
    lines = cfg.lines()
    count = len(lines)
    knee = cfg.flat_below_hz * cfg.period_s           # as a bin
    amps = [math.sqrt(max(l, knee)) for l in lines]    # a_l ~ sqrt(f_l), flat below the knee
    phases = [-math.pi * i * (i - 1) / count for i in range(1, count + 1)]   # Schroeder
    sig = [sum(a * math.cos(2.0 * math.pi * l * k / n + p) for a, l, p in zip(amps, lines, phases))
           for k in range(n)]
    rms = math.sqrt(sum(v * v for v in sig) / n)
    scale = cfg.axes[axis].excitation_rms_n / rms
    return [v * scale for v in sig]


@dataclass(frozen=True)
class Stroke:
    """One segment: ``kind`` move | stroke | hold of the active axis."""

    axis: int
    kind: str
    samples: int
    target_m: float = 0.0
    velocity_mps: float = 0.0


def plan(cfg: FrfConfig) -> list[Stroke]:
    """The experiment as segments of fixed length."""
    dt = cfg.sample_period_s
    n = lambda s: max(1, int(math.ceil(s / dt)))       # noqa: E731
    hold = n(cfg.hold_s)
    out: list[Stroke] = []
    for name in cfg.measure:
        i = AXES.index(name)
        ax = cfg.axes[i]
        lo, hi = ax.window_m
        span = hi - lo
        fast = 2.0 * ax.velocity_mps
        out.append(Stroke(i, 'move', n(profile_s(span, fast, ax.accel_mps2)) + hold, lo, fast))
        for s in range(ax.strokes):
            target = hi if s % 2 == 0 else lo
            out.append(Stroke(i, 'stroke', n(profile_s(span, ax.velocity_mps, ax.accel_mps2))
                              + hold, target, ax.velocity_mps))
        out.append(Stroke(i, 'move', n(profile_s(span, fast, ax.accel_mps2)) + hold,
                          0.5 * (lo + hi), fast))
    return out


def total_samples(cfg: FrfConfig) -> int:
    return sum(s.samples for s in plan(cfg))


def excitation(cfg: FrfConfig) -> tuple[list[list[float]], list[tuple[int, int, int, int]]]:
    """The excitation force each sample carries [[x, y] per sample], and the cruises
    [(axis, first sample, samples, segment)]: what the analysis needs, from the parameters
    alone (the same plan and profiles the core runs)."""
    segs = plan(cfg)
    total = sum(s.samples for s in segs)
    forces = [[0.0, 0.0] for _ in range(total)]
    cruises = []
    k0 = 0
    periods = {i: multisine(cfg, i) for i in {AXES.index(a) for a in cfg.measure}}
    dt = cfg.sample_period_s
    for index, seg in enumerate(segs):
        if seg.kind == 'stroke':
            ax = cfg.axes[seg.axis]
            lo, hi = ax.window_m
            start = lo if seg.target_m == hi else hi
            prof = Profile(0, start, seg.target_m, seg.velocity_mps, ax.accel_mps2)
            first = None
            for j in range(seg.samples):
                _q, _v, cruise = prof.at(j * dt)
                if cruise:
                    first = j if first is None else first
                    period = periods[seg.axis]
                    forces[k0 + j][seg.axis] = period[(j - first) % len(period)]
            if first is not None:
                length = sum(1 for j in range(seg.samples) if prof.at(j * dt)[2])
                cruises.append((seg.axis, k0 + first, length, index))
        k0 += seg.samples
    return forces, cruises


@dataclass
class FrfCore(PlanFeedback):
    """Runs the plan: ``update(k, counts)`` for encoder sample k returns the setpoint for k+1."""

    cfg: FrfConfig
    segments: list[Stroke] = field(init=False)

    def __post_init__(self) -> None:
        self.cfg.validate()
        self._start_plan(plan(self.cfg))
        self._force, _cruises = excitation(self.cfg)

    def _enter(self, i: int, q: tuple[float, float]) -> None:
        self._index = i
        seg = self.segments[i]
        for a in (0, 1):
            if self._hold[a] is None:
                self._hold[a] = q[a]
        ax = self.cfg.axes[seg.axis]
        lo, hi = ax.window_m
        start = q[seg.axis] if seg.kind == 'move' else (lo if seg.target_m == hi else hi)
        # a stroke runs the planned profile from the planned start, as excitation() does
        self._profile = Profile(self._starts[i], start, seg.target_m, seg.velocity_mps,
                                ax.accel_mps2)
        self._hold[seg.axis] = seg.target_m

    def update(self, k: int, counts: tuple[int, int], gap: int = 1) -> IdentOutput:
        """Encoder sample k -> the command for k+1 (applied over [t_(k+1), t_(k+2)))."""
        cfg = self.cfg
        q = (self.position(0, counts[0]), self.position(1, counts[1]))
        v = (self._velocity(0, q[0], gap), self._velocity(1, q[1], gap))
        if k + 1 >= self.total:
            return IdentOutput((0, 0), (0.0, 0.0), q, v, q, PHASE_HOLD, len(self.segments) - 1,
                               (False, False), True)
        i = self._index if self._index >= 0 else 0
        while i + 1 < len(self.segments) and k + 1 >= self._starts[i + 1]:
            i += 1
        if i != self._index:
            self._enter(i, q)
        seg = self.segments[i]
        t = (k + 1 - self._starts[i]) * cfg.sample_period_s
        forces, refs, phase = [0.0, 0.0], [0.0, 0.0], PHASE_HOLD
        for a in (0, 1):
            ax = cfg.axes[a]
            qr, vr = self._hold[a], 0.0
            if a == seg.axis:
                qr, vr, cruise = self._profile.at(t)
                phase = PHASE_CRUISE if cruise else (PHASE_MOVE if vr else PHASE_HOLD)
            forces[a] = ax.kp_npm * (qr - q[a]) + ax.kd_nspm * (vr - v[a]) + self._force[k + 1][a]
            refs[a] = qr
        da, sat = [], []
        for a in (0, 1):
            raw = int(math.floor(forces[a] * cfg.calibration[a].da_gain_counts_per_n + 0.5))
            sat.append(raw < cfg.da_min or raw > cfg.da_max)
            da.append(min(max(raw, cfg.da_min), cfg.da_max))
        return IdentOutput((da[0], da[1]), (forces[0], forces[1]), q, v, (refs[0], refs[1]),
                           phase, i, (sat[0], sat[1]), False)
