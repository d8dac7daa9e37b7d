"""The emulator's sample in numba kernels: the ``compiled`` engine of the Appendix plant
(:mod:`fast_plant` drives them; pure: no rclpy).

:func:`sample_step` is :func:`plant_kernels.plant_step` (``XYTablePlant.step``, bit-identical)
with the end-of-sample rest flag; :func:`encoder_cdr` and :func:`truth_cdr` write what
``conversions.EncoderPacker`` and ``conversions.TruthPacker`` pack, byte for byte, into a
message's CDR at the offsets of its fields (``xytable_common.cdr.CdrLayout.offsets``).
``src/xytable_hw_sim/test/test_fast_plant.py`` holds them to the Python plant and packers.

Layouts (float64 unless said): ``record[axis, :]`` (:data:`RECORD_COLS`): applied DA code,
saturated (0/1), motor force u/K [N], torque ripple [N], friction at the end of the sample
[N], at rest at the end of the sample (0/1); ``enc_off[]`` (int64): sec, nanosec, sample,
period, x counts, y counts, status; ``truth_off[]``: sec, nanosec, sample, the 10 float64
(position, velocity, friction, disturbance, motor force; x then y), da_applied x, y, stuck
x, y.
"""
from __future__ import annotations

from numba import njit

from xytable_common.numba_cache import drop_stale_cache
from xytable_hw_sim import plant_kernels
from xytable_hw_sim.plant_kernels import (P_ENCODER_OFFSET, P_ENCODER_SCALE, plant_step,
                                          round_half_away)

# numba checks only this file: plant_step and round_half_away are compiled into the kernels
drop_stale_cache(__file__, [__file__, plant_kernels.__file__])

(R_DA, R_SATURATED, R_MOTOR, R_RIPPLE, R_FRICTION, R_STUCK) = range(6)
RECORD_COLS = 6
TRUTH_VALUES = 10
_I32_MIN, _I32_MAX = -(1 << 31), (1 << 31) - 1
PACKED, NOT_PACKED = 0, 1          # NOT_PACKED: the Python packer's (and its error)


@njit(cache=True)
def sample_step(pp, state, draw_x, draw_y, ripple_on, da_limits, da_x, da_y, dt, record):
    """XYTablePlant.step of the Appendix plant into ``state`` and ``record``; returns the
    number of saturated axes."""
    n = plant_step(pp, state, draw_x, draw_y, ripple_on, da_limits, da_x, da_y, dt, record)
    for a in range(2):
        record[a, R_STUCK] = 1.0 if state[a, 1] == 0.0 else 0.0
    return n


@njit(cache=True)
def _put(buf, i, value, size):
    for b in range(size):
        buf[i + b] = (value >> (8 * b)) & 0xFF


@njit(cache=True)
def _fits_i32(v):
    return _I32_MIN <= v <= _I32_MAX


@njit(cache=True)
def _count(pp, state, a):
    """The encoder count of axis ``a``, and whether struct packs it as int32 (a position
    that is not finite does not)."""
    q = (state[a, 0] - pp[a, P_ENCODER_OFFSET]) / pp[a, P_ENCODER_SCALE]
    if not abs(q) < 4.0e9:                     # NaN too
        return 0, False
    c = round_half_away(q)
    return c, _fits_i32(c)


@njit(cache=True)
def encoder_cdr(pp, state, buf, off, sec, nanosec, sample, period_ns, status):
    """EncoderPacker.pack into ``buf``: PACKED, or NOT_PACKED (nothing of it trusted) for what
    struct would refuse (a count or second beyond int32)."""
    cx, ok_x = _count(pp, state, 0)
    cy, ok_y = _count(pp, state, 1)
    if not (ok_x and ok_y and _fits_i32(sec)):
        return NOT_PACKED
    _put(buf, off[0], sec, 4)
    _put(buf, off[1], nanosec, 4)
    _put(buf, off[2], sample, 8)
    _put(buf, off[3], period_ns, 4)
    _put(buf, off[4], cx, 4)
    _put(buf, off[5], cy, 4)
    buf[off[6]] = status
    return PACKED


@njit(cache=True)
def truth_cdr(state, record, has_record, buf, off, values, values_u8, sec, nanosec, sample):
    """TruthPacker.pack into ``buf`` (``record`` the sample's, or none before the first
    step): PACKED, or NOT_PACKED for a second beyond int32."""
    if not _fits_i32(sec):
        return NOT_PACKED
    _put(buf, off[0], sec, 4)
    _put(buf, off[1], nanosec, 4)
    _put(buf, off[2], sample, 8)
    for a in range(2):
        values[a] = state[a, 0]
        values[2 + a] = state[a, 1]
        if has_record:
            values[4 + a] = record[a, R_FRICTION]
            values[6 + a] = record[a, R_RIPPLE]
            values[8 + a] = record[a, R_MOTOR]
            da = int(record[a, R_DA])
            stuck = record[a, R_STUCK] != 0.0
        else:
            values[4 + a] = 0.0
            values[6 + a] = 0.0
            values[8 + a] = 0.0
            da = 0
            stuck = state[a, 1] == 0.0
        _put(buf, off[3 + TRUTH_VALUES + a], da, 4)
        buf[off[5 + TRUTH_VALUES + a]] = 1 if stuck else 0
    for i in range(8 * TRUTH_VALUES):
        buf[off[3] + i] = values_u8[i]
    return PACKED
