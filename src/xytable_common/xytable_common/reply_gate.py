"""Service answers that never wait on the sample path and are never lost (:class:`ReplyGate`).

Why. A service's answer travels on its own topic, from the server's reply writer to the
client's reply reader. A client that has just joined the graph can send its request before
the server has discovered its reply reader (``wait_for_service`` only says that the *client*
sees the server). rmw_fastrtps (Jazzy, ``__rmw_send_response``) then waits inside
``rcl_send_response`` for that reader to be matched, up to the reply writer's
``max_blocking_time`` (100 ms), and drops the answer when it is not ("client will not
receive response"; rclpy warns "failed to send response (timeout)"). rclpy holds the GIL
through that call, and the call runs in the node's housekeeping, on the thread that serves
the sample path: every new ``ros2 param``, ``ros2 lifecycle`` or Foxglove client could stall
the hardware by up to 100 ms an answer, and lose the answer the client then waits 60 s for.

What. Every answer goes out at once when the client's reply reader is already in this node's
graph (the request names it: rmw_fastrtps puts the reader's GUID into the request's
``writer_guid``). Otherwise the answer is held and sent from a timer of the node's own as
soon as the graph shows the reader (discovery pairs the writer with it in the same step), or
dropped after ``REPLY_HOLD_S`` with a warning (the client has gone). So ``rcl_send_response``
never waits, and no answer is lost to the race. ``held`` and ``dropped`` count them.

rclpy does not expose ``writer_guid``; :func:`reply_reader_gid` reads it from the
``rmw_service_info_t`` that rclpy's header object holds, and trusts what it read only when
the same bytes also give the request's ``source_timestamp`` and ``sequence_number`` as rclpy
reports them. When they do not (another rclpy or rmw layout), answers go out as rclpy sends
them, unchanged.
"""
from __future__ import annotations

import ctypes
import time
from typing import Any

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

REPLY_HOLD_S = 10.0     # an answer whose client's reply reader never appears is dropped [s]
POLL_S = 0.005          # how often held answers look at the graph again [s]

# pybind11 keeps an instance's C++ value behind one pointer after the PyObject header
# (refcount, type): the simple_value_holder of pybind11's ``instance`` struct.
_VALUE_PTR_OFFSET = 2 * ctypes.sizeof(ctypes.c_void_p)
# rmw_service_info_t: int64 source_timestamp, int64 received_timestamp, rmw_request_id_t
# request_id = {int8 writer_guid[16], int64 sequence_number}
_INFO_SIZE, _GUID_AT, _SEQ_AT = 40, 16, 32


def reply_reader_gid(header: Any) -> bytes | None:
    """The 16-byte GUID of the client's reply reader named by a request's header (rclpy's
    ``rmw_service_info_t``), or None when it cannot be read and checked."""
    if type(header) is not _rclpy.rmw_service_info_t:   # only rclpy's own holds that pointer
        return None
    try:
        source_ts = int(header.source_timestamp)
        sequence = int(header.request_id.sequence_number)
        address = ctypes.c_void_p.from_address(id(header) + _VALUE_PTR_OFFSET).value
    except (AttributeError, TypeError, ValueError):
        return None
    if not address:
        return None
    raw = ctypes.string_at(address, _INFO_SIZE)
    if (int.from_bytes(raw[0:8], 'little', signed=True) != source_ts
            or int.from_bytes(raw[_SEQ_AT:_SEQ_AT + 8], 'little', signed=True) != sequence):
        return None
    gid = raw[_GUID_AT:_SEQ_AT]
    # the reader bit of the entity kind (RTPS 9.3.1.2): a request that names its writer
    # instead (another rmw, an older client) names no reader to wait for
    return gid if gid[15] & 0x04 else None


def reply_topic(service_name: str) -> str:
    """The DDS topic of a service's answers (rmw_fastrtps' mangling)."""
    return f'rr{service_name}Reply'


class ReplyGate:
    """Holds a node's service answers until their client can receive them (module doc)."""

    def __init__(self, node, hold_s: float = REPLY_HOLD_S, clock=time.monotonic) -> None:
        self._node = node
        self._hold_s = hold_s
        self._clock = clock
        self._waiting: list = []       # [send, response, header, topic, gid, since]
        self._timer = None
        self._guarded: set[int] = set()   # id() of every service gated here
        self.held = 0                  # answers that had to wait for their reader
        self.dropped = 0               # answers whose reader never appeared

    def install(self) -> 'ReplyGate':
        """Gate the node's services, and each one it creates from now on."""
        for srv in list(self._node.services):
            self._guard(srv)
        create = self._node.create_service

        def create_service(*args, **kwargs):
            srv = create(*args, **kwargs)
            self._guard(srv)
            return srv
        self._node.create_service = create_service
        return self

    def _guard(self, srv) -> None:
        if id(srv) in self._guarded:
            return
        self._guarded.add(id(srv))
        send = srv.send_response
        topic = reply_topic(srv.service_name)     # expanded: srv_name may be '~/poke'

        def gated(response, header):
            self._send(send, response, header, topic)
        srv.send_response = gated

    def _reader_known(self, topic: str, gid: bytes) -> bool:
        infos = self._node.get_subscriptions_info_by_topic(topic, no_mangle=True)
        return any(bytes(i.endpoint_gid[:16]) == gid for i in infos)

    def _send(self, send, response, header, topic: str) -> None:
        gid = reply_reader_gid(header)
        if gid is None or self._reader_known(topic, gid):
            send(response, header)
            return
        self.held += 1
        self._waiting.append([send, response, header, topic, gid, self._clock()])
        if self._timer is None:
            self._timer = self._node.create_timer(POLL_S, self.poll)

    def poll(self) -> None:
        """Send the held answers whose reader has appeared; drop the ones too old."""
        now = self._clock()
        keep = []
        for item in self._waiting:
            send, response, header, topic, gid, since = item
            if self._reader_known(topic, gid):
                send(response, header)
            elif now - since > self._hold_s:
                self.dropped += 1
                self._node.get_logger().warning(
                    f'an answer on {topic[2:-5]} dropped: its client\'s reply reader did not '
                    f'appear within {self._hold_s:g} s (the client has gone)')
            else:
                keep.append(item)
        self._waiting = keep
        if not keep and self._timer is not None:
            self._node.destroy_timer(self._timer)
            self._timer = None

    @property
    def pending(self) -> int:
        """Answers held now."""
        return len(self._waiting)
