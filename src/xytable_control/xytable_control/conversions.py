"""Conversions between the controller/trajectory cores and xytable_msgs (the only such module)."""
from __future__ import annotations

import math

from builtin_interfaces.msg import Time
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


def unpack_chunk(chunk: ReferenceChunk) -> list[tuple[int, BufferedRef | None]]:
    """ReferenceChunk -> [(sample, buffered reference)]; None where a value is NaN or Inf."""
    out: list[tuple[int, BufferedRef | None]] = []
    for m in chunk.samples:
        pos = (float(m.position[0]), float(m.position[1]))
        vel = (float(m.velocity[0]), float(m.velocity[1]))
        acc = (float(m.acceleration[0]), float(m.acceleration[1]))
        if not all(math.isfinite(v) for v in pos + vel + acc):
            out.append((int(m.sample), None))
            continue
        out.append((int(m.sample), (pos, vel, acc, int(m.phase), int(m.cycle))))
    return out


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
