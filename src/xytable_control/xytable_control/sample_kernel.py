"""The compiled engine's nominal sample in one numba kernel: encoder CDR in, setpoint CDR out.

With the ``compiled`` engine the controller node answers the usual sample (the next one in
order, status OK, its own period, the reference of k and k + 1 here and finite, no live
parameter change, no re-entry, within its safety limits) with one call of
:func:`nominal_sample`: it decodes the EncoderSample's little-endian CDR, checks that the
sample is nominal, checks the safety limits, runs :func:`compiled_kernels.law_step` and writes
the AmplifierSetpoint's CDR, which the node then publishes. The Python around a sample
(decoding, the input gate's decision, the reference lookup, the safety check, the setpoint's
packing) cost the node three times the compiled law itself (``./xytable bench``: the
handling, take to publish, of the two engines).

Every other sample, and anything this kernel does not recognise, it leaves untouched
(``NOT_NOMINAL``, no state changed) to the node's general path, which is the reference: the
python engine always takes it. What the kernel checks mirrors :mod:`input_gate`
(``InputGate.decide``: a ``step`` with no gap), :mod:`safety` (``MotionSafety.check``) and
:mod:`xytable_common.cdr` (``unpack_stamped``); ``test_sample_kernel.py`` drives the two
engines' nodes through nominal and faulty sample sequences and requires the same messages.

Layouts (float64 unless said):

* ``ring[slot, :]`` (:data:`RING_COLS`): the reference of sample ``slot + n * len(ring)``:
  sample, valid (1: finite), q_d x, y, dq_d x, y, ddq_d x, y, phase, cycle;
* ``safety[]`` (:data:`SAFETY_SIZE`): following error limit x, y (0: off), travel min x, y,
  travel max x, y, allowed until (sample), allowed min x, y, allowed max x, y;
* ``setpoint[]`` (uint8): the AmplifierSetpoint's CDR with the node's frame_id, its stamp,
  sample and DA counts written at ``sp_off`` (the offsets of the sample and of x_da);
* ``res[]`` (int64, :data:`RES_SIZE`): sample, stamp sec, stamp nanosec, x counts, y counts;
* ``state[]`` (uint8): the ControllerState's CDR of the node's frame_id, friction model, mode
  and status OK, written by :func:`nominal_state` at ``state_off`` (:data:`S_SEC` ...);
  ``values`` (float64, :data:`STATE_VALUES`) is its scratch, ``values_u8`` a byte view of it.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from xytable_common.numba_cache import drop_stale_cache
from xytable_contract.codes import ENCODER_OK
from xytable_control import compiled_kernels
from xytable_control.compiled import NON_FINITE, NOT_NOMINAL, STEPPED
from xytable_control.compiled_kernels import (adapt, law_step, O_DA, O_FORCE, O_MEASURED,
                                              O_POSITION, O_S, O_SATURATED, O_VELOCITY)

# numba checks only this file: law_step is compiled into the kernel
drop_stale_cache(__file__, [__file__, compiled_kernels.__file__])

RING_COLS = 10
SAFETY_SIZE = 11
RES_SIZE = 5
# state_off[]: where nominal_state writes in the ControllerState's CDR (offsets in bytes)
(S_SEC, S_NANOSEC, S_SAMPLE, S_ARRAYS, S_DA, S_SATURATED, S_THETA, S_PHASE,
 S_CYCLE) = range(9)
STATE_OFF_SIZE = 9
STATE_VALUES = 14 + 18         # the 7 float64[2] arrays, then the 18 parameters
_BODY_SIZE = 21                  # sample (8), period (4), x (4), y (4), status (1)


@njit(cache=True)
def _u32(raw, i):
    return (np.int64(raw[i]) | (np.int64(raw[i + 1]) << 8) | (np.int64(raw[i + 2]) << 16)
            | (np.int64(raw[i + 3]) << 24))


@njit(cache=True)
def _i32(raw, i):
    v = _u32(raw, i)
    return v - (np.int64(1) << 32) if v >= (np.int64(1) << 31) else v


@njit(cache=True)
def _put(buf, i, value, size):
    for b in range(size):
        buf[i + b] = (value >> (8 * b)) & 0xFF


@njit(cache=True)
def _decode(raw, res):
    """An EncoderSample's little-endian CDR into res (sample, sec, nanosec, x, y); (status,
    period), or (-1, 0) for what unpack_stamped would not take as it is."""
    n = len(raw)
    if n < 16 or raw[0] != 0 or raw[1] != 1:
        return -1, 0
    off = 12 + _u32(raw, 12)
    off += (-off) % 8
    base = 4 + off
    if n < base + _BODY_SIZE or raw[base + 7] >= 0x80:     # beyond an int64 sample: general
        return -1, 0
    res[0] = _u32(raw, base) | (_u32(raw, base + 4) << 32)
    res[1], res[2] = _i32(raw, 4), _u32(raw, 8)
    res[3], res[4] = _i32(raw, base + 12), _i32(raw, base + 16)
    return np.int64(raw[base + 20]), _u32(raw, base + 8)


@njit(cache=True)
def _within_limits(k, res, now, cal, safety):
    """MotionSafety.check of sample k passes (measured from res' counts, desired now)."""
    for axis in range(2):
        q = cal[axis, 0] + cal[axis, 1] * np.float64(res[3 + axis])
        lo, hi = safety[2 + axis], safety[4 + axis]
        if k < safety[6]:
            lo, hi = min(lo, safety[7 + axis]), max(hi, safety[9 + axis])
        if not (lo <= q and q <= hi):
            return False
        limit = safety[axis]
        if limit > 0.0 and abs(now[2 + axis] - q) > limit:
            return False
    return True


@njit(cache=True)
def nominal_sample(raw, last, period_ns, ring, safety, setpoint, sp_off, res, inp, cal, kx,
                   kn, ka, kb, kbu, kl, kmass, law, flags, theta, force, deferred, out):
    """One encoder sample's CDR: STEPPED (law run, adaptation queued, setpoint written),
    NON_FINITE (law run, its result not finite: the node holds) or NOT_NOMINAL (nothing
    changed: the node's general path takes the sample)."""
    status, period = _decode(raw, res)
    k = res[0]
    if status != ENCODER_OK or period != period_ns or last < 0 or k != last + 1:
        return NOT_NOMINAL
    size = ring.shape[0]
    now, nxt = ring[k % size], ring[(k + 1) % size]
    if now[0] != k or now[1] == 0.0 or nxt[0] != k + 1 or nxt[1] == 0.0:
        return NOT_NOMINAL
    if not _within_limits(k, res, now, cal, safety):
        return NOT_NOMINAL
    inp[0], inp[1] = res[3], res[4]
    for i in range(6):
        inp[2 + i] = nxt[2 + i]
    if not law_step(inp, True, cal, kx, kn, ka, kb, kbu, kl, kmass, law, flags, theta, force,
                    deferred, out):
        return NON_FINITE
    _put(setpoint, 4, res[1], 4)
    _put(setpoint, 8, res[2], 4)
    _put(setpoint, sp_off[0], k + 1, 8)
    _put(setpoint, sp_off[1], np.int64(out[0, O_DA]), 4)
    _put(setpoint, sp_off[1] + 4, np.int64(out[1, O_DA]), 4)
    return STEPPED


@njit(cache=True)
def _put_bytes(buf, at, src, start, n):
    for i in range(n):
        buf[at + i] = src[start + i]


@njit(cache=True)
def nominal_state(res, ring, state, state_off, values, values_u8, law, flags, theta, theta0,
                  gains, lo, hi, deferred, cov_p, cov_p0, cov_idx, cov_nz, out):
    """After a STEPPED sample and its setpoint: the queued adaptation (compiled_kernels.adapt,
    the reference's adapt_deferred), then the sample's ControllerState written into ``state``
    (the fields of conversions.ControllerStatePacker.pack, with the reference of sample k
    from the ring). Returns saturated x + 2 * saturated y."""
    adapt(law, flags, theta, theta0, gains, lo, hi, deferred, cov_p, cov_p0, cov_idx, cov_nz)
    k = res[0]
    now = ring[k % ring.shape[0]]
    _put(state, state_off[S_SEC], res[1], 4)
    _put(state, state_off[S_NANOSEC], res[2], 4)
    _put(state, state_off[S_SAMPLE], k, 8)
    for a in range(2):
        measured = out[a, O_MEASURED]
        values[a] = measured
        values[2 + a] = now[2 + a]
        values[4 + a] = now[2 + a] - measured
        values[6 + a] = out[a, O_POSITION]
        values[8 + a] = out[a, O_VELOCITY]
        values[10 + a] = out[a, O_S]
        values[12 + a] = out[a, O_FORCE]
        _put(state, state_off[S_DA] + 4 * a, np.int64(out[a, O_DA]), 4)
        state[state_off[S_SATURATED] + a] = 1 if out[a, O_SATURATED] != 0.0 else 0
    for i in range(18):
        values[14 + i] = theta[i]
    _put_bytes(state, state_off[S_ARRAYS], values_u8, 0, 8 * 14)
    _put_bytes(state, state_off[S_THETA], values_u8, 8 * 14, 8 * 18)
    state[state_off[S_PHASE]] = np.uint8(now[8])
    _put(state, state_off[S_CYCLE], np.int64(now[9]), 4)
    return (1 if out[0, O_SATURATED] != 0.0 else 0) + (2 if out[1, O_SATURATED] != 0.0 else 0)
