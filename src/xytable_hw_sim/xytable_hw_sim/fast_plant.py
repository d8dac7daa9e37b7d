"""The emulator's ``compiled`` engine (``engine: compiled``; pure: no rclpy, needs numba).

:class:`CompiledPlant` is an Appendix :class:`plant.XYTablePlant` whose state lives in an
array that the kernels of :mod:`emulator_kernels` step; :class:`EncoderCdr` and
:class:`TruthCdr` write the node's per-sample messages from it. Every result is the Python
plant's and packers', bit for bit (the same arithmetic in the same order; the ripple drawn
from the same seeded generator, x then y), so the two engines give the same bag
(``src/xytable_hw_sim/test/test_fast_plant.py``, and the reference runs of
``tests/test_graph_run.py``). The plant with any of the real rig's effects on
(:mod:`rig_dynamics`) has no kernel: it steps in Python with either engine (the node's
``make_plant``).

An emulator sample's plant work (the step, the end-stop check, the encoder's and the
truth's CDR) with each engine: ``./xytable bench``'s ``emulator_sample_us`` and
``emulator_sample_us_compiled`` (BENCHMARKS.md).
"""
from __future__ import annotations

import time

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
        t0 = time.perf_counter()     # every kernel compiled (or loaded) now, never in a sample
        _warm(self.rows, self.state.copy(), self._ripple_on, self._limits, self._dt)
        self.first_call_s = time.perf_counter() - t0
        self._step = entry_point(ek.sample_step)          # then called by its entry point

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
    """A message's CDR written by a kernel (by its compiled entry point: CompiledPlant
    compiled it) into a copy of the Python packer's blank message, for a CompiledPlant
    (conversions.packers pairs them); what the kernel leaves is the Python packer's."""

    def __init__(self, python, kernel) -> None:
        self._python = python
        self._buf = np.frombuffer(python.blank, np.uint8).copy()
        self._off = np.array(python.offsets, np.int64)
        self._kernel = entry_point(kernel)


class EncoderCdr(_Packer):
    """conversions.EncoderPacker's ``pack`` for a CompiledPlant, by the kernel."""

    def __init__(self, python) -> None:
        super().__init__(python, ek.encoder_cdr)

    def pack(self, plant: CompiledPlant, sample: int, t_ns: int, period_ns: int,
             status: int) -> bytes:
        sec, nanosec = divmod(t_ns, 1_000_000_000)
        if self._kernel(plant.rows, plant.state, self._buf, self._off, sec, nanosec, sample,
                        period_ns, status) == ek.PACKED:
            return self._buf.tobytes()
        return self._python.pack(plant, sample, t_ns, period_ns, status)


class TruthCdr(_Packer):
    """conversions.TruthPacker's ``pack`` for a CompiledPlant and its KernelRecords, by the
    kernel."""

    def __init__(self, python) -> None:
        super().__init__(python, ek.truth_cdr)
        self._values = np.zeros(ek.TRUTH_VALUES)
        self._bytes = self._values.view(np.uint8)
        self._none = np.zeros((2, ek.RECORD_COLS))

    def pack(self, plant: CompiledPlant, rec: KernelRecord | None, sample: int,
             t_ns: int) -> bytes:
        sec, nanosec = divmod(t_ns, 1_000_000_000)
        record = self._none if rec is None else rec.values
        if self._kernel(plant.state, record, rec is not None, self._buf, self._off,
                        self._values, self._bytes, sec, nanosec, sample) == ek.PACKED:
            return self._buf.tobytes()
        return self._python.pack(plant, rec, sample, t_ns)


def _warm(rows, state, ripple_on: bool, limits, dt: float) -> None:
    """Every kernel called once on scratch arrays of the types the engine passes."""
    record, values = np.zeros((2, ek.RECORD_COLS)), np.zeros(ek.TRUTH_VALUES)
    buf, off = np.zeros(256, np.uint8), np.arange(20, dtype=np.int64)
    ek.sample_step(rows, state, 0.5, 0.5, ripple_on, limits, 0, 0, dt, record)
    ek.encoder_cdr(rows, state, buf, off, 0, 0, 0, 0, 0)
    ek.truth_cdr(state, record, True, buf, off, values, values.view(np.uint8), 0, 0, 0)


def warm() -> float:
    """The engine's kernels compiled, or loaded from numba's cache (tools/bootstrap.sh, after
    a build); seconds taken."""
    from xytable_hw_sim.rig_params import RigParams
    from xytable_hw_sim.table2 import table2_axes
    return CompiledPlant(RigParams(*table2_axes(), 0.001), 1, (0.8, 0.8)).first_call_s


if __name__ == '__main__':          # python -m xytable_hw_sim.fast_plant (tools/bootstrap.sh)
    import sys
    print(f'[xytable] numba kernels of the emulator compiled or loaded in {warm():.1f} s',
          file=sys.stderr)
