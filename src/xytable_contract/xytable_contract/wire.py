"""The wire protocol between the driver and an amplifier/encoder board. Pure (no ROS, no I/O).

Frame (little endian)::

    0xA5 0x5A | type u8 | seq u16 | len u8 | payload[len] | crc u16

``crc`` is CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF) over type, seq, len and payload.
``seq`` counts the frames of one direction (wraps at 2**16); a gap is a lost frame.

Host -> board:

===========  =====  ==========================================================================
SETPOINT     0x10   u32 sample, i16 x_da, i16 y_da: DA setpoints applied from instant `sample`
ARM          0x11   u32 sample_period_us, u8 mode (0 realtime, 1 lockstep), u16 watchdog_samples:
                    start sampling at sample 0 (the first ARM of a boot), resume after a
                    STOP at the next sample with a latched fault cleared, or clear a
                    latched fault while running
STOP         0x12   (empty): zero current, stop sampling (the sample count is kept)
===========  =====  ==========================================================================

Board -> host:

===========  =====  ==========================================================================
SAMPLE       0x20   u32 sample, i32 x_counts, i32 y_counts, u8 status (EncoderSample.STATUS_*)
HELLO        0x21   u32 boot_id, u16 firmware, u8 state (0 idle, 1 running, 2 fault): sent by
                    an idle board every 0.2 s and once after every (re)boot
COUNTERS     0x22   u32 x 7: crc_errors, seq_gaps, late, missing, rejected, saturated, faults
FAULT        0x23   u32 sample, u8 cause (FAULT_*), u8 axes (bit 0 x, bit 1 y), i32 x_counts,
                    i32 y_counts: why the amplifiers tripped, and where the table was; sent when
                    the fault latches and with every COUNTERS frame while it stays latched
===========  =====  ==========================================================================

Board behaviour: it samples at t_k = k * period and sends SAMPLE k; a SETPOINT for k + 1
is latched at t_(k+1) (late ones at the next instant), exactly as the emulator node's
amplifier stage; no valid SETPOINT for `watchdog_samples` -> zero current, status FAULT,
until ARM. In lockstep mode the board sends SAMPLE k, waits for SETPOINT k + 1 and then
integrates; it repeats SAMPLE k every 50 ms while it waits, so a lost frame costs time, not
the run.
"""
from __future__ import annotations

from dataclasses import dataclass
import binascii
import struct

SYNC = b'\xa5\x5a'
SETPOINT = 0x10
ARM = 0x11
STOP = 0x12
SAMPLE = 0x20
HELLO = 0x21
COUNTERS = 0x22
FAULT = 0x23
MODE_REALTIME = 0
MODE_LOCKSTEP = 1
STATE_IDLE, STATE_RUNNING, STATE_FAULT = 0, 1, 2
# FAULT causes
FAULT_WATCHDOG, FAULT_TRAVEL_LIMIT, FAULT_LOCKSTEP_TIMEOUT, FAULT_OTHER = 1, 2, 3, 4
FAULT_CAUSES = {FAULT_WATCHDOG: 'watchdog (no valid setpoint)',
                FAULT_TRAVEL_LIMIT: 'travel limit (end stop)',
                FAULT_LOCKSTEP_TIMEOUT: 'no setpoint (lockstep timeout)',
                FAULT_OTHER: 'amplifier fault'}

_PAYLOAD = {
    SETPOINT: struct.Struct('<Ihh'),
    ARM: struct.Struct('<IBH'),
    STOP: struct.Struct('<'),
    SAMPLE: struct.Struct('<IiiB'),
    HELLO: struct.Struct('<IHB'),
    COUNTERS: struct.Struct('<7I'),
    FAULT: struct.Struct('<IBBii'),
}
_HEAD = struct.Struct('<BHB')
MAX_FRAME = 2 + _HEAD.size + 255 + 2


def crc16_ccitt(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE; crc16_ccitt(b'123456789') == 0x29B1. binascii's crc_hqx is this CRC
    (poly 0x1021, no reflection, no final xor) in C: four CRCs a sample on the driver's path,
    ~160 times faster than the bitwise loop (test_wire checks both against each other)."""
    return binascii.crc_hqx(data, crc)


@dataclass(frozen=True)
class Frame:
    """A decoded frame."""

    type: int
    seq: int
    fields: tuple


def encode(ftype: int, seq: int, *fields) -> bytes:
    """Build a frame of a known type."""
    body = _HEAD.pack(ftype, seq & 0xFFFF, _PAYLOAD[ftype].size) + _PAYLOAD[ftype].pack(*fields)
    return SYNC + body + struct.pack('<H', crc16_ccitt(body))


class FrameParser:
    """Incremental parser of a byte stream: resynchronises on garbage, checks CRCs and lengths,
    and counts sequence gaps (lost frames) per stream."""

    def __init__(self) -> None:
        self._buf = bytearray()
        self.crc_errors = 0
        self.bad_frames = 0        # unknown type or wrong length
        self.skipped_bytes = 0
        self.seq_gaps = 0          # frames lost between two received ones
        self._last_seq: int | None = None

    def reset_sequence(self) -> None:
        """Forget the last sequence number (after a board reset)."""
        self._last_seq = None

    def feed(self, data: bytes) -> list[Frame]:
        """Add received bytes; return the complete, valid frames."""
        self._buf += data
        out: list[Frame] = []
        buf = self._buf
        while True:
            start = buf.find(SYNC)
            if start < 0:
                keep = 1 if buf[-1:] == SYNC[:1] else 0
                self.skipped_bytes += len(buf) - keep
                del buf[:len(buf) - keep]
                break
            if start:
                self.skipped_bytes += start
                del buf[:start]
            if len(buf) < 2 + _HEAD.size:
                break
            ftype, seq, length = _HEAD.unpack_from(buf, 2)
            total = 2 + _HEAD.size + length + 2
            if len(buf) < total:
                break
            body = bytes(buf[2:total - 2])
            (crc,) = struct.unpack_from('<H', buf, total - 2)
            if crc != crc16_ccitt(body):
                self.crc_errors += 1
                self.skipped_bytes += 2
                del buf[:2]            # resync after this SYNC
                continue
            del buf[:total]
            fmt = _PAYLOAD.get(ftype)
            if fmt is None or fmt.size != length:
                self.bad_frames += 1
                continue
            if self._last_seq is not None:
                gap = (seq - self._last_seq - 1) & 0xFFFF
                if gap < 0x8000:
                    self.seq_gaps += gap
            self._last_seq = seq
            out.append(Frame(ftype, seq, fmt.unpack(body[_HEAD.size:])))
        return out


class Sequencer:
    """Sequence numbers of one sending direction."""

    def __init__(self) -> None:
        self.seq = 0

    def next(self) -> int:
        """The next sequence number."""
        s = self.seq
        self.seq = (self.seq + 1) & 0xFFFF
        return s
