"""The emulator's packed PlantTruth against rclpy's serialisation of the same message."""
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from xytable_msgs.msg import EncoderSample, PlantTruth

from xytable_common.cdr import clock_cdr
from xytable_hw_sim import conversions
from xytable_hw_sim.plant import XYTablePlant
from xytable_hw_sim.rig_params import RigParams
from xytable_hw_sim.table2 import table2_axes


def _same(packed: bytes, msg) -> None:
    """Same length as rclpy's bytes and the same message back (rclpy leaves its alignment
    padding uninitialised, so the bytes themselves differ there)."""
    assert len(packed) == len(serialize_message(msg))
    assert deserialize_message(packed, type(msg)) == msg


@pytest.mark.parametrize('frame_id', ['', 'x', 'xyt', 'xytable', 'rig_2_frame'])
def test_packed_truth_is_what_rclpy_serialises(frame_id):
    x, y = table2_axes()
    plant = XYTablePlant(RigParams(x, y, 0.001), 3, (0.81, 0.79))
    packer = conversions.TruthPacker(frame_id)
    _same(packer.pack(plant, None, 0, 0), conversions.truth_msg(plant, None, 0, 0, frame_id))
    for k in range(1, 300):
        rec = plant.step(int(900 * (-1) ** (k // 50)), -3000 if k % 7 else 40)
        t_ns = k * 1_000_000 + 1_999_999_999 * (k % 3)
        _same(packer.pack(plant, rec, k, t_ns), conversions.truth_msg(plant, rec, k, t_ns, frame_id))


@pytest.mark.parametrize('frame_id', ['', 'xy', 'xytable', 'rig_2_frame'])
def test_packed_encoder_sample_is_what_rclpy_serialises(frame_id):
    x, y = table2_axes()
    plant = XYTablePlant(RigParams(x, y, 0.005), 1, (0.31, 1.29))
    packer = conversions.EncoderPacker(frame_id)
    for k, status in ((0, 0), (1, 1), (2**33, 2)):
        plant.step(2047, -2048)
        t_ns = k * 5_000_000
        _same(packer.pack(plant, k, t_ns, 5_000_000, status),
              conversions.encoder_msg(plant, k, t_ns, 5_000_000, status, frame_id))
    assert isinstance(conversions.encoder_msg(plant, 0, 0, 1, 0, ''), EncoderSample)


@pytest.mark.parametrize('frame_id', ['', 'x', 'xy', 'xyt', 'xytable', 'rig_2_frame', 'abcdefg'])
def test_setpoint_decode_matches_rclpy(frame_id):
    from xytable_msgs.msg import AmplifierSetpoint
    for sec, nsec, k, x, y in ((0, 0, 1, 0, 0), (12, 999_999_999, 2**35, -2048, 2047),
                               (2**31 - 1, 5, 2**64 - 1, -2**31, 2**31 - 1)):
        msg = AmplifierSetpoint(sample=k, x_da=x, y_da=y)
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
        msg.header.frame_id = frame_id
        assert conversions.setpoint_from_cdr(serialize_message(msg)) == (k, x, y)


def test_setpoint_decode_refuses_garbage():
    from xytable_msgs.msg import AmplifierSetpoint
    raw = serialize_message(AmplifierSetpoint(sample=3, x_da=1, y_da=-1))
    for bad in (raw[:9], b'\x00\x00' + raw[2:7], b''):
        with pytest.raises(ValueError, match='not an AmplifierSetpoint'):
            conversions.setpoint_from_cdr(bad)


@pytest.mark.parametrize('t_ns', [0, 1, 999_999_999, 1_000_000_000, 5 * 10**9 + 7, 2**31 * 10**9 - 1])
def test_packed_clock_is_what_rclpy_serialises(t_ns):
    from rosgraph_msgs.msg import Clock
    msg = Clock(clock=conversions.stamp(t_ns))
    assert clock_cdr(t_ns) == bytes(serialize_message(msg))   # no padding in it
