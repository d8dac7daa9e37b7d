"""Serialising fixed-layout messages to CDR with ``struct``, and reading the sample path's
stamped ones back (pure: no rclpy).

The per-sample record streams (the emulator's ``table/truth``, the controller's
``controller/state``) have a layout that is fixed once the node's strings (frame_id, friction
model) are: building the rosidl Python message and letting rclpy serialise it cost about a
tenth of a 1 kHz period for the controller state. :class:`CdrLayout` computes the XCDR1
little-endian layout (alignment counted from the end of the 4-byte encapsulation header, as
rclpy and Fast DDS do); the node publishes the packed bytes. Each layout is checked against
rclpy's ``serialize_message`` in the tests of the package that uses it.
"""
from __future__ import annotations

import struct

_SIZES = {'b': 1, 'B': 1, '?': 1, 'h': 2, 'H': 2, 'i': 4, 'I': 4, 'q': 8, 'Q': 8, 'd': 8,
          'f': 4}
ENCAPSULATION_LE = b'\x00\x01\x00\x00'


class CdrLayout:
    """Build a layout field by field (``add('d', 2)``, ``add_string('xytable')``), then
    ``pack(*values)`` with the values of the non-constant fields, in order."""

    def __init__(self) -> None:
        self._parts: list = []            # bytes (constants) or (struct.Struct, n values)
        self._fmt: list[str] = []
        self._values = 0
        self._offset = 0
        self.offsets: list[int] = []      # each value's byte offset in the packed message

    def _align(self, n: int) -> None:
        pad = (-self._offset) % n
        if pad:
            self._fmt.append(f'{pad}x')
            self._offset += pad

    def _flush(self) -> None:
        if self._fmt:
            self._parts.append((struct.Struct('<' + ''.join(self._fmt)), self._values))
            self._fmt, self._values = [], 0

    def add(self, code: str, count: int = 1) -> 'CdrLayout':
        """``count`` primitives of struct ``code`` (a fixed-size array when count > 1)."""
        size = _SIZES[code]
        self._align(size)
        # (the encapsulation header's 4 bytes come before the offsets alignment counts in)
        self.offsets += [4 + self._offset + size * i for i in range(count)]
        self._fmt.append(f'{count}{code}')
        self._values += count
        self._offset += size * count
        return self

    def add_string(self, text: str) -> 'CdrLayout':
        """A constant string: its length prefix, bytes and NUL become part of the layout."""
        data = text.encode('utf-8') + b'\x00'
        self._align(4)
        self._flush()
        self._parts.append(struct.pack('<I', len(data)) + data)
        self._offset += 4 + len(data)
        return self

    def pack(self, *values) -> bytes:
        """The serialised message, encapsulation header included."""
        self._flush()
        out = [ENCAPSULATION_LE]
        i = 0
        for part in self._parts:
            if isinstance(part, bytes):
                out.append(part)
            else:
                st, n = part
                out.append(st.pack(*values[i:i + n]))
                i += n
        if i != len(values):
            raise ValueError(f'CdrLayout.pack: {len(values)} values for a layout of {i}')
        return b''.join(out)


_STAMP_AND_NAME = struct.Struct('<iII')    # header.stamp sec, nanosec, frame_id length


def unpack_stamped(raw: bytes, body: struct.Struct, align: int = 8) -> tuple | None:
    """A message that is a std_msgs/Header followed by fixed-size fields (``body``, its first
    field aligned to ``align``), from little-endian CDR: (stamp sec, nanosec, *body values).
    None when ``raw`` is not little-endian CDR (the caller falls back to rclpy);
    struct.error when it is too short. The sample path's decoders use it instead of building
    the rosidl message, whose Python setters cost more than the rest of taking a sample."""
    if raw[:2] != ENCAPSULATION_LE[:2]:
        return None
    sec, nanosec, name_len = _STAMP_AND_NAME.unpack_from(raw, 4)
    off = 12 + name_len                   # CDR alignment counts from after the header
    off += (-off) % align
    return (sec, nanosec, *body.unpack_from(raw, 4 + off))


_CLOCK = struct.Struct('<4siI')            # the encapsulation header, sec, nanosec


def clock_cdr(t_ns: int) -> bytes:
    """rosgraph_msgs/Clock at ``t_ns`` serialised (the lockstep hardware publishes one a
    sample: the rosidl message and rclpy's serialisation of it cost more than this pack)."""
    sec, nanosec = divmod(t_ns, 1_000_000_000)
    return _CLOCK.pack(ENCAPSULATION_LE, sec, nanosec)
