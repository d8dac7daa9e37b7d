"""Conversions between the emulator core and xytable_msgs (the only core<->message module)."""
from __future__ import annotations

from builtin_interfaces.msg import Time
from rosgraph_msgs.msg import Clock
from xytable_msgs.msg import EncoderSample, PlantTruth

from xytable_hw_sim.plant import SampleRecord, XYTablePlant


def stamp(t_ns: int) -> Time:
    """Integer nanoseconds -> builtin_interfaces/Time."""
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


def clock_msg(t_ns: int) -> Clock:
    """The sample clock as rosgraph_msgs/Clock."""
    return Clock(clock=stamp(t_ns))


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
