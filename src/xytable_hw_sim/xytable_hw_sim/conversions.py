"""Conversions between the emulator core and xytable_msgs (the only core<->message module)."""
from __future__ import annotations

import struct

from builtin_interfaces.msg import Time
from xytable_common.cdr import unpack_stamped
from xytable_msgs.msg import EncoderSample, PlantTruth

from xytable_hw_sim.plant import SampleRecord, XYTablePlant


def stamp(t_ns: int) -> Time:
    """Integer nanoseconds -> builtin_interfaces/Time."""
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


_SETPOINT_BODY = struct.Struct('<Qii')      # sample, x_da, y_da (8-aligned)


def setpoint_from_cdr(raw: bytes) -> tuple[int, int, int]:
    """A serialised AmplifierSetpoint -> (sample, x_da, y_da): a struct decode of
    little-endian CDR (the rosidl message's Python setters cost more than the rest of taking
    a setpoint; checked against rclpy's serialisation in the tests), rclpy's deserialisation
    for what it does not take. Raises ValueError for bytes that are not one."""
    try:
        got = unpack_stamped(raw, _SETPOINT_BODY)
        if got is not None:
            return got[2:]
        from rclpy.serialization import deserialize_message
        from xytable_msgs.msg import AmplifierSetpoint
        m = deserialize_message(raw, AmplifierSetpoint)
    except (struct.error, TypeError, RuntimeError) as exc:
        raise ValueError(f'not an AmplifierSetpoint ({len(raw)} bytes): {exc}') from None
    return int(m.sample), int(m.x_da), int(m.y_da)


def encoder_msg(plant: XYTablePlant, sample: int, t_ns: int, period_ns: int, status: int,
                frame_id: str) -> EncoderSample:
    """The encoder reading of sample k."""
    msg = EncoderSample()
    msg.header.stamp = stamp(t_ns)
    msg.header.frame_id = frame_id
    msg.sample = sample
    msg.sample_period_ns = period_ns
    msg.x_counts, msg.y_counts = plant.encoder_counts()
    msg.status = status
    return msg


def truth_msg(plant: XYTablePlant, rec: SampleRecord | None, sample: int, t_ns: int,
              frame_id: str) -> PlantTruth:
    """The emulator's true state at sample k and what acted over the sample before it."""
    msg = PlantTruth()
    msg.header.stamp = stamp(t_ns)
    msg.header.frame_id = frame_id
    msg.sample = sample
    msg.position = list(plant.position_m)
    msg.velocity = list(plant.velocity_mps)
    if rec is not None:
        ax, ay = rec.axes
        msg.friction_force = [ax.friction_n, ay.friction_n]
        msg.disturbance_force = [ax.disturbance_n, ay.disturbance_n]
        msg.motor_force = [ax.motor_force_n, ay.motor_force_n]
        msg.da_applied = [int(rec.da_applied[0]), int(rec.da_applied[1])]
        msg.stuck = [bool(ax.stuck), bool(ay.stuck)]
    else:
        vx, vy = plant.velocity_mps
        msg.stuck = [vx == 0.0, vy == 0.0]
    return msg


class _Layout:
    """A packer's CdrLayout (``_layout``), as the compiled engine's kernels write it."""

    _layout = None

    @property
    def offsets(self) -> list[int]:
        """Each field's byte offset in the packed message (fast_plant writes there)."""
        return self._layout.offsets

    @property
    def blank(self) -> bytes:
        """The packed message with every field 0 (its frame_id and padding in place)."""
        return self._layout.pack(*[0] * len(self._layout.offsets))


class TruthPacker(_Layout):
    """PlantTruth straight to CDR bytes (xytable_common.cdr), for the per-sample path: the same
    content as :func:`truth_msg` (tested against rclpy's serialisation)."""

    def __init__(self, frame_id: str) -> None:
        from xytable_common.cdr import CdrLayout
        self._layout = (CdrLayout().add('i').add('I').add_string(frame_id).add('Q').add('d', 10)
                        .add('i', 2).add('?', 2))

    def pack(self, plant: XYTablePlant, rec: SampleRecord | None, sample: int, t_ns: int) -> bytes:
        """The serialised PlantTruth of sample k."""
        sec, nsec = divmod(t_ns, 1_000_000_000)
        px, py = plant.position_m
        vx, vy = plant.velocity_mps
        if rec is not None:
            ax, ay = rec.axes
            return self._layout.pack(sec, nsec, sample, px, py, vx, vy, ax.friction_n,
                                     ay.friction_n, ax.disturbance_n, ay.disturbance_n,
                                     ax.motor_force_n, ay.motor_force_n, int(rec.da_applied[0]),
                                     int(rec.da_applied[1]), bool(ax.stuck), bool(ay.stuck))
        return self._layout.pack(sec, nsec, sample, px, py, vx, vy, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                 0, 0, vx == 0.0, vy == 0.0)


class EncoderPacker(_Layout):
    """EncoderSample straight to CDR bytes: the same content as :func:`encoder_msg` (tested),
    for the sample path, where the encoder is the message the controller waits for."""

    def __init__(self, frame_id: str) -> None:
        from xytable_common.cdr import CdrLayout
        self._layout = (CdrLayout().add('i').add('I').add_string(frame_id).add('Q').add('I')
                        .add('i', 2).add('B'))

    def pack(self, plant: XYTablePlant, sample: int, t_ns: int, period_ns: int,
             status: int) -> bytes:
        """The serialised EncoderSample of sample k."""
        sec, nsec = divmod(t_ns, 1_000_000_000)
        cx, cy = plant.encoder_counts()
        return self._layout.pack(sec, nsec, sample, period_ns, cx, cy, status)


def packers(plant, frame_id: str):
    """(encoder, truth) packers of a plant's per-sample messages: the kernels' (fast_plant)
    for the compiled engine's plant."""
    encoder, truth = EncoderPacker(frame_id), TruthPacker(frame_id)
    if engine_of(plant) != 'compiled':
        return encoder, truth
    from xytable_hw_sim.fast_plant import EncoderCdr, TruthCdr       # numba
    return EncoderCdr(encoder), TruthCdr(truth)


def engine_of(plant) -> str:
    """What steps the plant: compiled (fast_plant.CompiledPlant) or python."""
    return 'compiled' if getattr(plant, 'engine', 'python') == 'compiled' else 'python'


def engine_said(plant) -> str:
    """The plant's engine as the node's configure log says it, with the kernels' first call
    (compile or cache load, paid at configure and never in a sample)."""
    if engine_of(plant) != 'compiled':
        return 'python'
    return f'compiled (first call, compile or cache load: {plant.first_call_s:.2f} s)'
