"""Fields read from the CDR of a rig message without deserialising it (pure: no rclpy): what
the recorder needs of each message it writes, at a per-message cost it can afford."""
from __future__ import annotations

import struct


def stamp_ns(cdr: bytes) -> int:
    """The builtin_interfaces/Time that opens a CDR message (rosgraph_msgs/Clock) [ns]."""
    sec, nanosec = struct.unpack_from('<iI', cdr, 4)
    return sec * 1_000_000_000 + nanosec


def encoder_sample(cdr: bytes) -> tuple[int, int]:
    """The ``sample`` and ``status`` fields of an xytable_msgs/EncoderSample in CDR, without
    deserialising: after the header (Time, then frame_id as uint32 length + characters) at
    8-byte alignment, then sample_period_ns, x_counts, y_counts and status."""
    end = 16 + struct.unpack_from('<I', cdr, 12)[0]
    at = 4 + ((end - 4 + 7) // 8) * 8
    return struct.unpack_from('<Q', cdr, at)[0], cdr[at + 20]
