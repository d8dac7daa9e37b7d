"""The controller's fast ReferenceChunk decoding against rclpy's own (de)serialisation."""
import math

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from xytable_msgs.msg import AmplifierSetpoint, ControllerState, EncoderSample, ReferenceChunk

from xytable_control import conversions
from xytable_control.trajectory import ReferencePoint


def _chunk(frame_id: str, n: int, bad: int | None = None) -> ReferenceChunk:
    rng = np.random.default_rng(len(frame_id) * 31 + n)
    points = []
    for i in range(n):
        v = rng.normal(size=6).tolist()
        if i == bad:
            v[3] = math.nan
        points.append(ReferencePoint((v[0], v[1]), (v[2], v[3]), (v[4], v[5]),
                                     phase=i % 3, cycle=7 * i))
    msg = conversions.reference_chunk(2**33 + 5, points, 1_000_000, 2**40 + 3, 123_456_789)
    msg.header.frame_id = frame_id
    return msg


@pytest.mark.parametrize('frame_id', ['', 'x', 'xy', 'xyt', 'xytable', 'xytable_frame'])
@pytest.mark.parametrize('n', [0, 1, 2, 25, 100])
def test_decode_matches_rclpy(frame_id, n):
    msg = _chunk(frame_id, n, bad=1 if n > 1 else None)
    raw = serialize_message(msg)
    period, total, samples = conversions.decode_reference_chunk(raw)
    assert (period, total) == (1_000_000, 2**40 + 3)
    back = deserialize_message(raw, ReferenceChunk)
    want = conversions.samples_array(back)
    assert samples.tobytes() == want.tobytes() or np.array_equal(
        samples[['sample', 'phase', 'cycle']], want[['sample', 'phase', 'cycle']])
    fast, slow = conversions.unpack_samples(samples), conversions.unpack_samples(want)
    assert len(fast) == n
    for (k1, r1), (k2, r2) in zip(fast, slow):
        assert k1 == k2
        assert (r1 is None) == (r2 is None)
        if r1 is not None:
            assert r1 == r2
    if n > 1:
        assert fast[1][1] is None                        # the NaN sample is flagged bad
        assert fast[0][1][0] == list(msg.samples[0].position)
        assert fast[0][1][3:] == (0, 0) and fast[n - 1][0] == 2**33 + 5 + n - 1


def test_not_little_endian_cdr_falls_back():
    raw = bytearray(serialize_message(_chunk('xy', 3)))
    raw[:2] = b'\x00\x00'                    # big-endian CDR header
    assert conversions.decode_reference_chunk(bytes(raw)) is None


@pytest.mark.parametrize('frame_id,model', [('', 'full'), ('xytable', 'none'), ('ab', 'coulomb'),
                                            ('rig_2_frame', 'viscous')])
def test_packed_controller_state_is_what_rclpy_serialises(frame_id, model):
    from xytable_control.controller import StepOutput
    packer = conversions.ControllerStatePacker(frame_id, model)
    rng = np.random.default_rng(5)
    theta = rng.normal(size=18).tolist()
    out = StepOutput((2047, -12), (1.5, -2.25), (True, False), (0.8, 0.7), (0.81, 0.71),
                     (0.1, -0.2), (0.01, 0.02))
    ref = ([0.805, 0.69], [0.1, 0.0], [0.0, 1.0], 1, 3)
    for args in ((7, 123_456_789_012, 2, 0, True, out, ref, theta),
                 (2**40, 5, 0, 1, False, None, ref, theta),
                 (0, 0, 1, 2, True, out, None, [0.0] * 18),
                 (3, 9, 2, 1, False, None, None, theta)):
        sample, t_ns, mode, status, dd, o, r, th = args
        msg = conversions.controller_state(sample, t_ns, frame_id, mode, status, model, dd, o, r, th)
        packed = packer.pack(sample, t_ns, mode, status, dd, o, r, th)
        # rclpy leaves its alignment padding uninitialised: compare length and content
        assert len(packed) == len(serialize_message(msg)), args
        assert deserialize_message(packed, ControllerState) == msg, args


@pytest.mark.parametrize('frame_id,model', [('', 'full'), ('xytable', 'none'), ('abc', 'coulomb')])
def test_the_packers_offsets_are_where_their_values_are(frame_id, model):
    """CdrLayout.offsets (what the compiled nominal sample writes at): each value read back
    from its offset."""
    import struct
    sp = conversions.SetpointPacker(frame_id)
    raw = sp.pack(-5, 999, 2**40 + 3, -2048, 2047)
    for (code, value), off in zip((('i', -5), ('I', 999), ('Q', 2**40 + 3), ('i', -2048),
                                   ('i', 2047)), sp.offsets):
        assert struct.unpack_from('<' + code, raw, off)[0] == value
    from xytable_control.controller import StepOutput
    st = conversions.ControllerStatePacker(frame_id, model)
    out = StepOutput((7, -9), (1.5, -2.5), (True, False), (0.1, 0.2), (0.3, 0.4), (0.5, 0.6),
                     (0.7, 0.8))
    theta = [float(i) + 0.25 for i in range(18)]
    ref = ([0.9, 1.0], [0.0] * 2, [0.0] * 2, 3, 77)
    raw = st.pack(2**33, 5_000_000_007, 2, 1, True, out, ref, theta)
    off = st.offsets
    assert len(off) == 44
    assert struct.unpack_from('<i', raw, off[0])[0] == 5
    assert struct.unpack_from('<Q', raw, off[2])[0] == 2**33 and raw[off[3]] == 2
    floats = [struct.unpack_from('<d', raw, o)[0] for o in off[6:20]]
    assert floats[:4] == [0.1, 0.2, 0.9, 1.0] and floats[-2:] == [1.5, -2.5]
    assert [struct.unpack_from('<i', raw, o)[0] for o in off[20:22]] == [7, -9]
    assert [raw[o] for o in off[22:24]] == [1, 0]
    assert [struct.unpack_from('<d', raw, o)[0] for o in off[24:42]] == theta
    assert raw[off[42]] == 3 and struct.unpack_from('<I', raw, off[43])[0] == 77


@pytest.mark.parametrize('frame_id', ['', 'xyt', 'xytable'])
def test_packed_setpoint_is_what_rclpy_serialises(frame_id):
    packer = conversions.SetpointPacker(frame_id)
    for sec, nsec, k, x, y in ((0, 0, 1, 0, 0), (12, 999_999_999, 2**35, -2048, 2047),
                               (2**31 - 1, 5, 7, -32768, 32767)):
        msg = AmplifierSetpoint(sample=k, x_da=x, y_da=y)
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
        msg.header.frame_id = frame_id
        packed = packer.pack(sec, nsec, k, x, y)
        assert len(packed) == len(serialize_message(msg))
        assert deserialize_message(packed, AmplifierSetpoint) == msg


@pytest.mark.parametrize('frame_id', ['', 'x', 'xy', 'xyt', 'xytable', 'xytable_frame', 'abcdefg'])
def test_encoder_decode_matches_rclpy(frame_id):
    for sec, nsec, k, period, x, y, status in (
            (0, 0, 0, 1_000_000, 0, 0, 0), (12, 999_999_999, 2**35, 5_000_000, -2**31, 2**31 - 1, 2),
            (2**31 - 1, 5, 2**64 - 1, 2**32 - 1, -7, 123_456, 1)):
        msg = EncoderSample(sample=k, sample_period_ns=period, x_counts=x, y_counts=y,
                            status=status)
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
        msg.header.frame_id = frame_id
        view = conversions.encoder_from_cdr(serialize_message(msg))
        assert (view.sample, view.sample_period_ns, view.x_counts, view.y_counts,
                view.status) == (k, period, x, y, status)
        assert (view.header.stamp.sec, view.header.stamp.nanosec) == (sec, nsec)


def test_encoder_decode_falls_back_and_refuses_garbage():
    msg = EncoderSample(sample=9, sample_period_ns=1000, x_counts=-3, y_counts=4, status=0)
    raw = serialize_message(msg)
    with pytest.raises(ValueError, match='not an EncoderSample'):
        conversions.encoder_from_cdr(raw[:10])
    with pytest.raises(ValueError, match='not an EncoderSample'):
        conversions.encoder_from_cdr(b'\x00\x00' + raw[2:6])   # big-endian, truncated


@pytest.mark.parametrize('frame_id', ['', 'x', 'xyt', 'xytable_frame'])
@pytest.mark.parametrize('n', [0, 1, 3, 25])
def test_chunk_serialised_here_is_what_rclpy_serialises(frame_id, n):
    """reference_chunk_cdr (the trajectory node's) gives rclpy's bytes for the same chunk,
    but for the padding (rclpy leaves whatever was in its buffer there, this writes zeros):
    the same length, the same message when rclpy reads it, the same bytes outside padding."""
    msg = _chunk(frame_id, n, bad=1 if n > 1 else None)
    points = [ReferencePoint(tuple(m.position), tuple(m.velocity), tuple(m.acceleration),
                             phase=m.phase, cycle=m.cycle) for m in msg.samples]
    ours = conversions.reference_chunk_cdr(2**33 + 5, points, 1_000_000, 2**40 + 3,
                                           123_456_789, frame_id)
    theirs = bytes(serialize_message(msg))
    assert len(ours) == len(theirs)
    back = deserialize_message(ours, ReferenceChunk)
    assert back.header == msg.header and back.total_samples == msg.total_samples
    assert back.sample_period_ns == msg.sample_period_ns
    assert [serialize_message(a) == serialize_message(b) or (a.sample, a.phase, a.cycle) ==
            (b.sample, b.phase, b.cycle) and np.array_equal(
                [*a.position, *a.velocity, *a.acceleration],
                [*b.position, *b.velocity, *b.acceleration], equal_nan=True)
            for a, b in zip(back.samples, msg.samples)] == [True] * n
    differ = [i for i, (x, y) in enumerate(zip(ours, theirs)) if x != y]
    assert all(ours[i] == 0 for i in differ), differ     # only padding differs
