"""The emulator's ``compiled`` engine (``engine: compiled``; pure: no rclpy, needs numba).

:class:`CompiledPlant` is an Appendix :class:`plant.XYTablePlant` whose state lives in an
array that the kernels of :mod:`emulator_kernels` step; :class:`EncoderCdr` and
:class:`TruthCdr` write the node's per-sample messages from it. Every result is the Python
plant's and packers', bit for bit (the same arithmetic in the same order; the ripple drawn
from the same seeded generator, x then y), so the two engines give the same bag
(``tests/test_fast_plant.py``). The plant with any of the real rig's effects on
(:mod:`rig_dynamics`) has no kernel: it steps in Python with either engine (the node's
``make_plant``).

What the Python plant's per-sample work cost the emulator here (``./xytable bench``:
``plant_step_us`` and ``plant_step_us_compiled``): its step, the end-stop check and the
encoder's and truth's packing ~10 us a sample in Python, a few in the kernels.
"""
from __future__ import annotations

import numpy as np

from xytable_common.numba_cache import entry_point
from xytable_hw_sim import emulator_kernels as ek
from xytable_hw_sim.appendix_axis import AxisStep
from xytable_hw_sim.plant import XYTablePlant
from xytable_hw_sim.plant_kernels import plant_rows


class KernelRecord:
    """A sample's :class:`plant.SampleRecord`, read from the kernel's record (a copy).
    ``values`` is the record itself (emulator_kernels' layout); ``reversals`` is not
    counted."""

    __slots__ = ('values',)

    def __init__(self, values: np.ndarray) -> None:
        self.values = values

    @property
    def da_applied(self) -> tuple[int, int]:
        return int(self.values[0, ek.R_DA]), int(self.values[1, ek.R_DA])

    @property
    def saturated(self) -> tuple[bool, bool]:
        return bool(self.values[0, ek.R_SATURATED]), bool(self.values[1, ek.R_SATURATED])

    @property
    def axes(self) -> tuple[AxisStep, AxisStep]:
        x, y = self.values.tolist()
        return tuple(AxisStep(motor_force_n=r[ek.R_MOTOR], disturbance_n=r[ek.R_RIPPLE],
                              friction_n=r[ek.R_FRICTION], stuck=bool(r[ek.R_STUCK]))
                     for r in (x, y))


class CompiledPlant(XYTablePlant):
    """The Appendix plant, stepped by :func:`emulator_kernels.sample_step`."""

    engine = 'compiled'

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.params.appendix:
            raise ValueError('the compiled plant is the Appendix plant: with a rig effect on '
                             'use XYTablePlant (as the node make_plant does)')
        (x, y) = self.initial_position_m
        self.state = np.array([[float(x), 0.0], [float(y), 0.0]])
        self.rows = plant_rows(self.params)
        self._limits = np.array([self.params.da_min, self.params.da_max], np.int64)
        self._record = np.zeros((2, ek.RECORD_COLS))
        self._ripple_on, self._dt = bool(self.params.ripple_enabled), self.params.sample_period_s
        # compiled (or loaded) now, on copies; then called by its entry point (numba_cache)
        ek.sample_step(self.rows, self.state.copy(), 0.5, 0.5, self._ripple_on, self._limits,
                       0, 0, self._dt, self._record.copy())
        self._step = entry_point(ek.sample_step)

    def step(self, da_x: int, da_y: int) -> KernelRecord:
        draw = self._rng.random
        draw_x = draw()
        draw_y = draw()
        self.saturation_count += self._step(
            self.rows, self.state, draw_x, draw_y, self._ripple_on, self._limits, int(da_x),
            int(da_y), self._dt, self._record)
        self.sample += 1
        return KernelRecord(self._record.copy())

    def _axis_states(self):
        out = []
        for axis, (z, v) in enumerate(self.state.tolist()):
            def stop(at, axis=axis):
                self.state[axis, 0], self.state[axis, 1] = at, 0.0
            out.append(('xy'[axis], z, v, stop))
        return out

    def hit_end_stops(self, limits_m: tuple[float, float, float, float]) -> list[str]:
        (zx, _vx), (zy, _vy) = self.state.tolist()
        if limits_m[0] <= zx <= limits_m[1] and limits_m[2] <= zy <= limits_m[3]:
            return []                      # the usual sample: clear of the stops
        return super().hit_end_stops(limits_m)

    def encoder_counts(self) -> tuple[int, int]:
        (zx, _vx), (zy, _vy) = self.state.tolist()
        return self.counts_of(zx, zy)

    @property
    def position_m(self) -> tuple[float, float]:
        (zx, _vx), (zy, _vy) = self.state.tolist()
        return zx, zy

    @property
    def velocity_mps(self) -> tuple[float, float]:
        (_zx, vx), (_zy, vy) = self.state.tolist()
        return vx, vy


class _Packer:
    """A message's CDR written by a kernel (through numba's dispatcher the first time, then
    by its entry point) into a copy of the Python packer's blank message."""

    def __init__(self, python, kernel) -> None:
        self._python = python
        self._buf = np.frombuffer(python.blank, np.uint8).copy()
        self._off = np.array(python.offsets, np.int64)
        self._dispatcher = kernel
        self._kernel = self._first

    def _first(self, *args) -> int:
        code = self._dispatcher(*args)
        self._kernel = entry_point(self._dispatcher)
        return code


class EncoderCdr(_Packer):
    """conversions.EncoderPacker's ``pack`` for a CompiledPlant, by the kernel; the Python
    packer ``python`` for any other plant and for what the kernel leaves to it."""

    def __init__(self, python) -> None:
        super().__init__(python, ek.encoder_cdr)

    def pack(self, plant, sample: int, t_ns: int, period_ns: int, status: int) -> bytes:
        if isinstance(plant, CompiledPlant):
            sec, nanosec = divmod(t_ns, 1_000_000_000)
            if self._kernel(plant.rows, plant.state, self._buf, self._off, sec, nanosec,
                            sample, period_ns, status) == ek.PACKED:
                return self._buf.tobytes()
        return self._python.pack(plant, sample, t_ns, period_ns, status)


class TruthCdr(_Packer):
    """conversions.TruthPacker's ``pack`` for a CompiledPlant, by the kernel (the Python
    packer ``python`` otherwise)."""

    def __init__(self, python) -> None:
        super().__init__(python, ek.truth_cdr)
        self._values = np.zeros(ek.TRUTH_VALUES)
        self._bytes = self._values.view(np.uint8)
        self._none = np.zeros((2, ek.RECORD_COLS))

    def pack(self, plant, rec, sample: int, t_ns: int) -> bytes:
        if isinstance(plant, CompiledPlant) and (rec is None or isinstance(rec, KernelRecord)):
            sec, nanosec = divmod(t_ns, 1_000_000_000)
            record = self._none if rec is None else rec.values
            if self._kernel(plant.state, record, rec is not None, self._buf, self._off,
                            self._values, self._bytes, sec, nanosec, sample) == ek.PACKED:
                return self._buf.tobytes()
        return self._python.pack(plant, rec, sample, t_ns)


def warm() -> float:
    """Every kernel of the engine called once (compiled, or loaded from numba's cache);
    seconds taken."""
    import time
    from xytable_hw_sim.rig_params import RigParams
    from xytable_hw_sim.table2 import table2_axes
    t0 = time.perf_counter()
    plant = CompiledPlant(RigParams(*table2_axes(), 0.001), 1, (0.8, 0.8))
    rec = plant.step(0, 0)
    buf, values = np.zeros(256, np.uint8), np.zeros(ek.TRUTH_VALUES)
    off = np.arange(20, dtype=np.int64)
    ek.encoder_cdr(plant.rows, plant.state, buf, off, 0, 0, 0, 0, 0)
    ek.truth_cdr(plant.state, rec.values, True, buf, off, values, values.view(np.uint8), 0, 0, 0)
    return time.perf_counter() - t0
