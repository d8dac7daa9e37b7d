"""Vectorised decoding of fixed-layout CDR messages (a speed path for bag_io; pure numpy).

Within one bag, every message of a topic such as ControllerState has the same CDR length
and field offsets (its strings do not change). For such a topic the offsets of the wanted
fields are found by serialising the first message twice with the rosbags typestore, the field
set to two values that differ in every byte, and comparing the two byte strings. All messages
are then decoded at once with numpy. The layout is verified against rosbags' own decoding of
the first and the last message; on any doubt the caller falls back to per-message decoding.
"""
from __future__ import annotations

import dataclasses

import numpy as np

_FILL = {1: (0x11, 0x22), 2: (0x1111, 0x2222), 4: (0x11111111, 0x22222222),
         8: (0x1111111111111111, 0x2222222222222222)}


def _value(current, fill_bytes: int):
    """A value of the same type/shape as ``current`` whose bytes are all ``fill_bytes``."""
    if isinstance(current, np.ndarray):
        arr = np.empty_like(current)
        arr.view(np.uint8)[...] = fill_bytes
        return arr
    if isinstance(current, bool):
        return fill_bytes == 0x22
    if isinstance(current, float):
        return float(np.frombuffer(bytes([fill_bytes]) * 8, dtype=np.float64)[0])
    if isinstance(current, int):
        return None            # handled by the caller with the field's size
    return None


def field_layout(typestore, msgtype: str, first, fields: dict[str, tuple[str, int]]):
    """Byte offsets of ``fields`` {name: (numpy dtype, count)} in the CDR of ``first``."""
    base = bytes(typestore.serialize_cdr(first, msgtype))
    layout = {}
    for name, (dtype, count) in fields.items():
        size = np.dtype(dtype).itemsize
        current = getattr(first, name)
        if isinstance(current, np.ndarray) and current.dtype == np.bool_:
            va, vb = np.zeros_like(current), np.ones_like(current)
        elif isinstance(current, bool):
            va, vb = False, True
        elif isinstance(current, (int, np.integer)) and not isinstance(current, bool):
            va, vb = _FILL[size]
        else:
            va, vb = _value(current, 0x11), _value(current, 0x22)
        a = bytes(typestore.serialize_cdr(dataclasses.replace(first, **{name: va}), msgtype))
        b = bytes(typestore.serialize_cdr(dataclasses.replace(first, **{name: vb}), msgtype))
        if len(a) != len(base) or len(b) != len(base):
            return None
        diff = [i for i, (x, y) in enumerate(zip(a, b)) if x != y]
        if not diff:
            return None
        expected = size * count
        start = diff[0]
        if diff[-1] - start + 1 > expected:
            return None
        layout[name] = (start, dtype, count)
    return layout


def decode_all(raws: list[bytes], layout: dict) -> dict[str, np.ndarray] | None:
    """Decode equal-length messages at the given offsets; None if lengths differ."""
    if not raws:
        return {}
    length = len(raws[0])
    if any(len(r) != length for r in raws):
        return None
    buf = np.frombuffer(b''.join(raws), dtype=np.uint8).reshape(len(raws), length)
    out = {}
    for name, (start, dtype, count) in layout.items():
        size = np.dtype(dtype).itemsize * count
        col = np.ascontiguousarray(buf[:, start:start + size]).view(dtype)
        out[name] = col.reshape(len(raws), count) if count > 1 else col.reshape(len(raws))
    return out


def decode_topic(typestore, msgtype: str, raws: list[bytes], fields: dict) -> dict | None:
    """Fast decode of one topic, verified on the first and last message; None to fall back."""
    if not raws:
        return {}
    first = typestore.deserialize_cdr(raws[0], msgtype)
    layout = field_layout(typestore, msgtype, first, fields)
    if layout is None:
        return None
    out = decode_all(raws, layout)
    if out is None:
        return None
    last = typestore.deserialize_cdr(raws[-1], msgtype)
    for name in fields:
        for i, msg in ((0, first), (len(raws) - 1, last)):
            want = np.asarray(getattr(msg, name))
            if not np.array_equal(np.asarray(out[name][i]).reshape(want.shape), want):
                return None
    return out
