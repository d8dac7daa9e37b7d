"""Conversions between the controller/trajectory cores and xytable_msgs (the only such module)."""
from __future__ import annotations

import struct
from typing import NamedTuple

import numpy as np

from builtin_interfaces.msg import Time
from xytable_common.cdr import ENCAPSULATION_LE, unpack_stamped
from xytable_msgs.msg import ControllerState, ReferenceChunk, ReferenceSample

from xytable_control.controller import StepOutput
from xytable_control.trajectory import ReferencePoint

# A buffered reference sample: (position, velocity, acceleration, phase, cycle)
BufferedRef = tuple[tuple[float, float], tuple[float, float], tuple[float, float], int, int]


def stamp(t_ns: int) -> Time:
    """Integer nanoseconds -> builtin_interfaces/Time."""
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


def reference_chunk(first: int, points: list[ReferencePoint], period_ns: int, total: int,
                    t_ns: int) -> ReferenceChunk:
    """Core reference points for samples first.. -> ReferenceChunk."""
    chunk = ReferenceChunk()
    chunk.header.stamp = stamp(t_ns)
    chunk.sample_period_ns = period_ns
    chunk.total_samples = total
    samples = []
    for i, p in enumerate(points):
        m = ReferenceSample()
        m.sample = first + i
        m.position = list(p.position)
        m.velocity = list(p.velocity)
        m.acceleration = list(p.acceleration)
        m.phase = p.phase
        m.cycle = p.cycle
        samples.append(m)
    chunk.samples = samples
    return chunk


def samples_array(chunk: ReferenceChunk):
    """The samples of a ReferenceChunk message as a REFERENCE_SAMPLE_CDR record array."""
    out = np.zeros(len(chunk.samples), REFERENCE_SAMPLE_CDR)
    for i, m in enumerate(chunk.samples):
        out[i] = (m.sample, m.position, m.velocity, m.acceleration, m.phase, b'', m.cycle)
    return out


# ReferenceSample in CDR (XCDR1): u64 sample, f64[2] position, velocity, acceleration,
# u8 phase, 3 bytes of padding, u32 cycle; 64 bytes, so every element stays 8-byte aligned.
REFERENCE_SAMPLE_CDR = np.dtype([('sample', '<u8'), ('position', '<f8', 2),
                                 ('velocity', '<f8', 2), ('acceleration', '<f8', 2),
                                 ('phase', 'u1'), ('_pad', 'V3'), ('cycle', '<u4')])
_CDR_LE = b'\x00\x01'


def _align(offset: int, n: int) -> int:
    return (offset + n - 1) // n * n


def decode_reference_chunk(raw: bytes):
    """A serialised ReferenceChunk -> (sample_period_ns, total_samples, samples), the samples a
    numpy record array of REFERENCE_SAMPLE_CDR, decoded without building a Python object per
    sample (the controller takes chunks on its sample path). None if ``raw`` is not
    little-endian CDR; the layout is checked against rclpy's deserialisation in the tests."""
    if raw[:2] != _CDR_LE:
        return None
    body = memoryview(raw)[4:]             # CDR alignment counts from after the header
    (name_len,) = np.frombuffer(body, '<u4', 1, 8)
    period_off, total_off, samples_off = _chunk_offsets(int(name_len))
    (period_ns,) = np.frombuffer(body, '<u4', 1, period_off)
    (total,) = np.frombuffer(body, '<u8', 1, total_off)
    (count,) = np.frombuffer(body, '<u4', 1, total_off + 8)
    if not count:
        return int(period_ns), int(total), np.zeros(0, REFERENCE_SAMPLE_CDR)
    samples = np.frombuffer(body, REFERENCE_SAMPLE_CDR, int(count), samples_off)
    return int(period_ns), int(total), samples


def _chunk_offsets(name_len: int) -> tuple[int, int, int]:
    """A ReferenceChunk's body offsets (after the 4-byte header) of sample_period_ns,
    total_samples (the samples' count follows it) and the first sample, for a frame_id of
    ``name_len`` bytes with its NUL."""
    period_off = _align(12 + name_len, 4)     # after stamp (8) and the string's length (4)
    total_off = _align(period_off + 4, 8)
    return period_off, total_off, _align(total_off + 12, 8)


def reference_chunk_cdr(first: int, points: list[ReferencePoint], period_ns: int, total: int,
                        t_ns: int, frame_id: str = '') -> bytes:
    """:func:`reference_chunk` serialised (little-endian CDR), written with numpy and
    struct: the rosidl message's per-sample setters cost the trajectory node most of its
    time (the layout is decode_reference_chunk's, checked against rclpy's serialisation in
    the tests)."""
    return reference_samples_cdr(first, reference_array(points), period_ns, total, t_ns,
                                 frame_id)


def reference_array(points: list[ReferencePoint]) -> np.ndarray:
    """ReferencePoints as a REFERENCE_SAMPLE_CDR array (the sample indices left 0)."""
    arr = np.zeros(len(points), REFERENCE_SAMPLE_CDR)
    if points:
        arr['position'] = [p.position for p in points]
        arr['velocity'] = [p.velocity for p in points]
        arr['acceleration'] = [p.acceleration for p in points]
        arr['phase'] = [p.phase for p in points]
        arr['cycle'] = [p.cycle for p in points]
    return arr


def reference_samples_cdr(first: int, arr: np.ndarray, period_ns: int, total: int, t_ns: int,
                          frame_id: str = '') -> bytes:
    """:func:`reference_chunk_cdr` of samples in a REFERENCE_SAMPLE_CDR array (its sample
    indices are set here: first, first + 1, ...)."""
    name = frame_id.encode() + b'\x00'
    off, total_off, samples_off = _chunk_offsets(len(name))
    if not len(arr):
        samples_off = total_off + 12              # no element: no alignment after the count
    sec, nanosec = divmod(t_ns, 1_000_000_000)
    body = bytearray(samples_off + 64 * len(arr))
    struct.pack_into('<iII', body, 0, sec, nanosec, len(name))
    body[12:12 + len(name)] = name
    struct.pack_into('<I', body, off, period_ns)
    struct.pack_into('<QI', body, total_off, total, len(arr))
    if len(arr):
        arr['sample'] = np.arange(first, first + len(arr), dtype=np.uint64)
        body[samples_off:] = arr.tobytes()
    return ENCAPSULATION_LE + bytes(body)


def reference_from_cdr(raw: bytes):
    """(sample_period_ns, total_samples, samples) of a ReferenceChunk's CDR: the fast decoder,
    or rclpy's deserialisation for what it does not take (not little-endian CDR)."""
    decoded = decode_reference_chunk(raw)
    if decoded is None:
        from rclpy.serialization import deserialize_message
        chunk = deserialize_message(raw, ReferenceChunk)
        decoded = (int(chunk.sample_period_ns), int(chunk.total_samples), samples_array(chunk))
    return decoded


class Stamp(NamedTuple):
    """A header stamp (builtin_interfaces/Time's fields)."""
    sec: int
    nanosec: int


class StampedHeader(NamedTuple):
    """The part of std_msgs/Header the sample path reads."""
    stamp: Stamp


class EncoderView(NamedTuple):
    """An EncoderSample's fields, decoded from its CDR without building the rosidl message
    (whose Python setters cost more than the rest of taking a sample); the same attribute
    names, so the controller reads either."""
    header: StampedHeader
    sample: int
    sample_period_ns: int
    x_counts: int
    y_counts: int
    status: int


_ENCODER_BODY = struct.Struct('<QIiiB')         # sample, period, x, y, status (8-aligned)


def encoder_from_cdr(raw: bytes) -> EncoderView:
    """A serialised EncoderSample -> EncoderView: a struct decode of little-endian CDR
    (checked against rclpy's serialisation in the tests), rclpy's deserialisation for what
    it does not take. Raises ValueError for bytes that are not an EncoderSample."""
    try:
        got = unpack_stamped(raw, _ENCODER_BODY)
        if got is not None:
            sec, nanosec, sample, period, x, y, status = got
            return EncoderView(StampedHeader(Stamp(sec, nanosec)), sample, period, x, y, status)
        from rclpy.serialization import deserialize_message
        from xytable_msgs.msg import EncoderSample
        m = deserialize_message(raw, EncoderSample)
    except (struct.error, TypeError, RuntimeError) as exc:
        raise ValueError(f'not an EncoderSample ({len(raw)} bytes): {exc}') from None
    return EncoderView(StampedHeader(Stamp(m.header.stamp.sec, m.header.stamp.nanosec)),
                       m.sample, m.sample_period_ns, m.x_counts, m.y_counts, m.status)


def unpack_samples(samples) -> list[tuple[int, BufferedRef | None]]:
    """Decoded reference samples -> [(sample, buffered reference)]; None where a value is NaN
    or Inf."""
    finite = (np.isfinite(samples['position']).all(axis=1)
              & np.isfinite(samples['velocity']).all(axis=1)
              & np.isfinite(samples['acceleration']).all(axis=1)).tolist()
    pos = samples['position'].tolist()
    vel = samples['velocity'].tolist()
    acc = samples['acceleration'].tolist()
    phase = samples['phase'].tolist()
    cycle = samples['cycle'].tolist()
    return [(k, (pos[i], vel[i], acc[i], phase[i], cycle[i]) if finite[i] else None)
            for i, k in enumerate(samples['sample'].tolist())]


class SetpointPacker:
    """AmplifierSetpoint straight to CDR bytes (the sample path): header stamp = t_k of the
    encoder sample answered, sample = k + 1 (tested against rclpy's serialisation)."""

    def __init__(self, frame_id: str) -> None:
        from xytable_common.cdr import CdrLayout
        self._layout = CdrLayout().add('i').add('I').add_string(frame_id).add('Q').add('i', 2)

    @property
    def offsets(self) -> list[int]:
        """The byte offsets of stamp sec, nanosec, sample, x_da, y_da in the message."""
        return self._layout.offsets

    def pack(self, sec: int, nanosec: int, sample: int, x_da: int, y_da: int) -> bytes:
        """The serialised AmplifierSetpoint."""
        return self._layout.pack(sec, nanosec, sample, x_da, y_da)


class ControllerStatePacker:
    """ControllerState straight to CDR bytes (xytable_common.cdr), for the per-sample path:
    the same content as :func:`controller_state` (tested against rclpy's serialisation)."""

    def __init__(self, frame_id: str, friction_model: str) -> None:
        from xytable_common.cdr import CdrLayout
        self._layout = (CdrLayout().add('i').add('I').add_string(frame_id).add('Q').add('B', 2)
                        .add_string(friction_model).add('?').add('d', 14).add('i', 2)
                        .add('?', 2).add('d', 18).add('B').add('I'))

    @property
    def offsets(self) -> list[int]:
        """Each value's byte offset in the packed message, in :meth:`pack`'s order: stamp
        sec, nanosec, sample, mode, status, direction_dependent, the 14 floats of the 7
        arrays, da x, y, saturated x, y, the 18 parameters, phase, cycle."""
        return self._layout.offsets

    def pack(self, sample: int, t_ns: int, mode: int, status: int, direction_dependent: bool,
             out: StepOutput | None, ref_now: BufferedRef | None, theta) -> bytes:
        """The serialised ControllerState."""
        sec, nsec = divmod(t_ns, 1_000_000_000)
        if ref_now is not None:
            desired, phase, cycle = ref_now[0], ref_now[3], ref_now[4]
        else:
            desired, phase, cycle = (0.0, 0.0), 0, 0
        if out is not None:
            meas = out.position_measured_m
            err = ((desired[0] - meas[0], desired[1] - meas[1]) if ref_now is not None
                   else (0.0, 0.0))
            arrays = (*meas, *desired, *err, *out.position_estimate_m, *out.velocity_estimate_mps,
                      *out.s_mps, *out.force_n)
            da, sat = out.da, out.saturated
        else:
            arrays = (0.0, 0.0, *desired) + (0.0,) * 10
            da, sat = (0, 0), (False, False)
        return self._layout.pack(sec, nsec, sample, mode, status, direction_dependent, *arrays,
                                 int(da[0]), int(da[1]), bool(sat[0]), bool(sat[1]),
                                 *_floats(theta), phase, cycle)


def controller_state(sample: int, t_ns: int, frame_id: str, mode: int, status: int,
                     friction_model: str, direction_dependent: bool, out: StepOutput | None,
                     ref_now: BufferedRef | None, theta: list[float]) -> ControllerState:
    """Core step output -> ControllerState."""
    msg = ControllerState()
    msg.header.stamp = stamp(t_ns)
    msg.header.frame_id = frame_id
    msg.sample = sample
    msg.mode = mode
    msg.status = status
    msg.friction_model = friction_model
    msg.direction_dependent = direction_dependent
    msg.parameters = [float(v) for v in theta]
    if ref_now is not None:
        msg.position_desired = list(ref_now[0])
        msg.phase = ref_now[3]
        msg.cycle = ref_now[4]
    if out is not None:
        msg.position_measured = list(out.position_measured_m)
        if ref_now is not None:
            msg.tracking_error = [ref_now[0][0] - out.position_measured_m[0],
                                  ref_now[0][1] - out.position_measured_m[1]]
        msg.position_estimate = list(out.position_estimate_m)
        msg.velocity_estimate = list(out.velocity_estimate_mps)
        msg.s = list(out.s_mps)
        msg.force = list(out.force_n)
        msg.da_command = [int(out.da[0]), int(out.da[1])]
        msg.saturated = [bool(out.saturated[0]), bool(out.saturated[1])]
    return msg


def _floats(values) -> list:
    """A list of floats from a list (engine python) or a numpy array (engine compiled; its
    tolist() is one call, not one conversion an element)."""
    to_list = getattr(values, 'tolist', None)
    return to_list() if to_list is not None else [float(v) for v in values]
