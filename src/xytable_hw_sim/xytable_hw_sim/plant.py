"""The XY-table simulation model of the paper's Appendix, as a pure sampled-data plant.

No ROS in here: the node (``sim_node.py``) owns a :class:`XYTablePlant` and calls
:meth:`XYTablePlant.step` once per sample period.

The model of one axis and how the Appendix's pseudo-code is read: :mod:`appendix_axis`.

Units are SI throughout (the Table 2 conversion lives in ``table2.py``).

The real rig's effects beyond this model (a flexible transmission, backlash, the current loop,
a transport delay, low-velocity friction, Coulomb drift) are in :mod:`rig_dynamics`; all are
off by default, and then this module's exact integration is the plant, unchanged.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
import math
import random

from xytable_hw_sim.appendix_axis import AxisState, AxisStep, round_half_away, step_axis

from xytable_hw_sim.rig_dynamics import EffectAxis
from xytable_hw_sim.rig_params import RigParams


@dataclass
class SampleRecord:
    """One sample of the rig: what was applied over [t_k, t_(k+1)) and the state at t_(k+1)."""

    da_applied: tuple[int, int]
    saturated: tuple[bool, bool]
    axes: tuple[AxisStep, AxisStep]


# The table's travel (end stops) x_min, x_max, y_min, y_max [m]: the 1 x 1 m working area of
# Section 2.1 around its centre (0.8, 0.8), where eq. (8) puts the task.
WORKING_AREA_M = (0.3, 1.3, 0.3, 1.3)


@dataclass
class XYTablePlant:
    """The emulated XY-table: holds both axes and the seeded torque-ripple generator."""

    params: RigParams
    seed: int = 0
    initial_position_m: tuple[float, float] = (0.8, 0.8)
    saturation_count: int = 0
    sample: int = 0
    _x: AxisState = field(init=False)
    _y: AxisState = field(init=False)
    _rng: random.Random = field(init=False)
    _rig: list | None = field(init=False)
    _delayed: deque = field(init=False)

    def __post_init__(self) -> None:
        self.params.validate()
        for v in self.initial_position_m:
            if not math.isfinite(v):
                raise ValueError(f'initial_position_m = {self.initial_position_m!r} must be finite')
        self._x = AxisState(float(self.initial_position_m[0]))
        self._y = AxisState(float(self.initial_position_m[1]))
        self._rng = random.Random(self.seed)
        p = self.params
        # the real rig's effects (rig_dynamics), when any is on; else the Appendix, exactly
        self._rig = None if p.appendix else [
            EffectAxis(ap, e, z0, p.sample_period_s, self.seed, name)
            for name, ap, e, z0 in zip('xy', (p.x, p.y), p.effects, self.initial_position_m)]
        self._delayed = deque([(0, 0)] * p.delay_samples)

    def saturate(self, da: int) -> tuple[int, bool]:
        """Clamp a DA code to the converter range; return (code, saturated)."""
        lo, hi = self.params.da_min, self.params.da_max
        if da < lo:
            return lo, True
        if da > hi:
            return hi, True
        return da, False

    def step(self, da_x: int, da_y: int) -> SampleRecord:
        """Apply the DA setpoints over one sample period and advance both axes."""
        p = self.params
        dt = p.sample_period_s
        ux, sat_x = self.saturate(int(da_x))
        uy, sat_y = self.saturate(int(da_y))
        self.saturation_count += int(sat_x) + int(sat_y)
        if p.delay_samples:              # the transport delay: applied that many samples late
            self._delayed.append((ux, uy))
            ux, uy = self._delayed.popleft()
        # Ripple: one uniform draw per axis per sample, x first; drawn even when disabled so
        # that switching it off leaves the rest of the stream unchanged.
        rx = 2.0 * p.x.ripple_n * (self._rng.random() - 0.5)
        ry = 2.0 * p.y.ripple_n * (self._rng.random() - 0.5)
        if not p.ripple_enabled:
            rx = ry = 0.0
        fx = ux / p.x.da_gain_counts_per_n
        fy = uy / p.y.da_gain_counts_per_n
        if self._rig is not None:
            sx, sy = self._rig_step(fx, rx, fy, ry)
        else:
            sx = step_axis(p.x, self._x, fx + rx, dt)
            sy = step_axis(p.y, self._y, fy + ry, dt)
        sx.motor_force_n, sx.disturbance_n = fx, rx
        sy.motor_force_n, sy.disturbance_n = fy, ry
        self.sample += 1
        return SampleRecord((ux, uy), (sat_x, sat_y), (sx, sy))

    def _rig_step(self, fx: float, rx: float, fy: float, ry: float) -> tuple[AxisStep, AxisStep]:
        """Both axes with the rig's effects over one sample (rig_dynamics.EffectAxis)."""
        out = []
        for axis, f, r in zip(self._rig, (fx, fy), (rx, ry)):
            axis.step(f, r)
            out.append(AxisStep(friction_n=axis.friction_n, stuck=axis.at_rest))
        return out[0], out[1]

    def _axis_states(self):
        """(name, position, velocity, stop(z)) per axis, of the table (the carriage)."""
        if self._rig is not None:
            return [(n, a.position_m, a.velocity_mps, a.stop_at) for n, a in zip('xy', self._rig)]
        out = []
        for name, state in (('x', self._x), ('y', self._y)):
            def stop(z, state=state):
                state.position_m, state.velocity_mps = z, 0.0
            out.append((name, state.position_m, state.velocity_mps, stop))
        return out

    def hit_end_stops(self, limits_m: tuple[float, float, float, float]) -> list[str]:
        """The table's end stops (x_min, x_max, y_min, y_max) [m], the hardware travel limit.

        An axis found beyond a stop at the end of a sample is stopped on it (a rigid stop:
        position on the stop, velocity zero). Returns what was hit, e.g. "x = 1.3021 m beyond
        the end stop at 1.3 m" (empty when nothing was).
        """
        hits = []
        for (name, z, _v, stop_at), lo, hi in zip(self._axis_states(), limits_m[0::2],
                                                 limits_m[1::2]):
            if z < lo or z > hi:
                stop = lo if z < lo else hi
                hits.append(f'{name} = {z:.4f} m beyond the end stop at {stop:g} m')
                stop_at(stop)
        return hits

    def block(self, axis: int, at_m: float, side: float) -> bool:
        """An obstacle at ``at_m`` on one axis (0 x, 1 y) that the carriage, on the ``side``
        of it (-1 below, +1 above), cannot pass: found beyond it at the end of a sample, the
        axis is stopped on it (position on it, velocity zero). True if it was."""
        _name, z, _v, stop_at = self._axis_states()[axis]
        if (z - at_m) * side >= 0.0:
            return False
        stop_at(at_m)
        return True

    def ripple_draws(self, samples: int) -> list[float]:
        """The ripple generator's next 2 x ``samples`` uniform draws, in the order
        :meth:`step` takes them (x then y, a sample after another), for an engine that
        integrates in the plant's place (xytable_bringup.engine.headless_jit); they are used up."""
        return [self._rng.random() for _ in range(2 * samples)]

    def encoder_counts(self) -> tuple[int, int]:
        """Measured output pos = round((z - off) / fac) per axis [counts] (on the rig: z of the
        side the encoder is on, the motor shaft unless configured otherwise)."""
        if self._rig is not None:
            zx, zy = (a.encoder_position_m for a in self._rig)
        else:
            zx, zy = self._x.position_m, self._y.position_m
        return self.counts_of(zx, zy)

    def counts_of(self, zx: float, zy: float) -> tuple[int, int]:
        """The encoder counts of the positions (x, y) [m] of the encoders' sides."""
        px, py = self.params.x, self.params.y
        return (round_half_away((zx - px.encoder_offset_m) / px.encoder_scale_m_per_count),
                round_half_away((zy - py.encoder_offset_m) / py.encoder_scale_m_per_count))

    @property
    def substeps(self) -> int:
        """Sub-steps a sample (the rig's effects; 1: the Appendix's exact integration)."""
        return max(a.n_sub for a in self._rig) if self._rig is not None else 1

    @property
    def position_m(self) -> tuple[float, float]:
        """True positions (x, y) of the table (on the rig: the carriage) [m]."""
        if self._rig is not None:
            return self._rig[0].position_m, self._rig[1].position_m
        return self._x.position_m, self._y.position_m

    @property
    def velocity_mps(self) -> tuple[float, float]:
        """True velocities (x, y) of the table [m/s]."""
        if self._rig is not None:
            return self._rig[0].velocity_mps, self._rig[1].velocity_mps
        return self._x.velocity_mps, self._y.velocity_mps
