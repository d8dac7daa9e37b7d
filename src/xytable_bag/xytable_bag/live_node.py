"""A live view of a run over the Foxglove WebSocket protocol (``ros2 run xytable_bag live_node``,
``./xytable run --live [PORT]``).

Serves every recorded topic of the rig (the recorder's list) as ros-foxglove-bridge does:
subprotocol ``foxglove.websocket.v1``, one channel per topic with encoding ``cdr`` and its ROS 2
message definition (``ros2msg``, the type with every type it uses, as rosbag2 writes it into an
MCAP), and each message's CDR as it came off DDS, so Foxglove and its open-source fork
Lichtblick decode it themselves. Timestamps are the sample clock in lockstep (the newest
/clock, also sent as the server's time: capability ``time``) and the reception time in
realtime, so a lockstep run plays in sim time however fast it goes. The transient-local topics
(the reference path and chunks, the run end, parameter changes) are kept as DDS keeps them and
sent to a channel's first subscriber when it subscribes, as a late-joining ROS subscriber
gets them. The server is the maintained ``foxglove-websocket`` package (0.1.4): ``foxglove-sdk`` on
the registries (0.30) speaks only ``foxglove.sdk.v1``, which the ``@foxglove/ws-protocol``
client refuses.

The view is a subscriber like any other: it never holds the run up (the hardware does not wait
for it). It ends ``linger_s`` after the hardware's FINISHED sample, so a client sees the end.
Layout for Foxglove: docs/foxglove/xytable_layout.json (the same opens a recorded bag).
"""
from __future__ import annotations

import asyncio
import collections
import threading
import time

from rclpy.qos import DurabilityPolicy

from rclpy.node import Node
from xytable_contract.topics import CLOCK_TOPIC, ENCODER_TOPIC
from xytable_common.node_utils import ConfigError, declare_schema
from xytable_common.runner import run_node

from xytable_bag.cdr_peek import encoder_sample, stamp_ns
from xytable_bag.params import LIVE_PARAMS
from xytable_bag.rig_io import MSG_CLASSES, topic_qos
from xytable_bag.typestore import RIG_TOPICS, rig_typestore
from xytable_contract.codes import ENCODER_FINISHED
from xytable_contract.topics import absolute


def channels(topics) -> list[dict]:
    """The Foxglove channel of each topic: its ROS 2 type and full message definition."""
    store = rig_typestore()
    out = []
    for topic in topics:
        msgtype = RIG_TOPICS[topic]
        schema, _md5 = store.generate_msgdef(msgtype, ros_version=2)
        out.append({'topic': topic, 'encoding': 'cdr', 'schemaName': msgtype,
                    'schema': schema, 'schemaEncoding': 'ros2msg'})
    return out


class _Server:
    """The Foxglove WebSocket server in its own thread and asyncio loop; the node hands it
    messages from its callbacks (thread-safe, never blocking the node)."""

    def __init__(self, host: str, port: int, name: str, chans: list[dict],
                 latched: dict[str, int]) -> None:
        self._loop = asyncio.new_event_loop()
        self._latched = latched             # topic -> history depth (transient local)
        self._history: dict[int, collections.deque] = {}
        self._queue: asyncio.Queue | None = None
        self.ids: dict[str, int] = {}
        self.error: BaseException | None = None
        self._ready = threading.Event()
        self._stop = None
        self._thread = threading.Thread(target=self._run, args=(host, port, name, chans),
                                        name='foxglove-ws', daemon=True)
        self._thread.start()
        self._ready.wait(30.0)
        if self.error is not None:
            raise self.error
        if not self._ready.is_set():
            raise RuntimeError('the Foxglove WebSocket server did not start within 30 s')

    def _run(self, host, port, name, chans) -> None:
        asyncio.set_event_loop(self._loop)
        try:
            self._loop.run_until_complete(self._serve(host, port, name, chans))
        except BaseException as exc:  # noqa: BLE001 - reported to the node
            self.error = exc
            self._ready.set()

    async def _serve(self, host, port, name, chans) -> None:
        from foxglove_websocket.server import FoxgloveServer, FoxgloveServerListener
        self._queue = asyncio.Queue()
        self._stop = asyncio.Event()
        history = self._history

        class Listener(FoxgloveServerListener):
            async def on_subscribe(self, server, channel_id) -> None:
                for t_ns, data in list(history.get(channel_id, ())):
                    await server.send_message(channel_id, t_ns, data)

        async with FoxgloveServer(host, port, name, capabilities=['time']) as server:
            server.set_listener(Listener())
            for chan in chans:
                self.ids[chan['topic']] = chan_id = await server.add_channel(chan)
                if chan['topic'] in self._latched:
                    history[chan_id] = collections.deque(maxlen=self._latched[chan['topic']])
            self._ready.set()
            while not (self._stop.is_set() and self._queue.empty()):
                try:
                    chan_id, t_ns, data, is_time = await asyncio.wait_for(self._queue.get(), 0.1)
                except asyncio.TimeoutError:
                    continue
                if chan_id in history:
                    history[chan_id].append((t_ns, data))
                await server.send_message(chan_id, t_ns, data)
                if is_time:
                    await server.broadcast_time(t_ns)

    def send(self, topic: str, t_ns: int, data: bytes, is_time: bool = False) -> None:
        self._loop.call_soon_threadsafe(self._queue.put_nowait,
                                        (self.ids[topic], t_ns, data, is_time))

    def close(self) -> None:
        if self._stop is not None and self._thread.is_alive():
            self._loop.call_soon_threadsafe(self._stop.set)
            self._thread.join(5.0)


class LiveViewNode(Node):
    """Forwards every rig topic to the Foxglove WebSocket clients."""

    def __init__(self) -> None:
        super().__init__('xytable_live')
        self.done = False
        p = declare_schema(self, LIVE_PARAMS)
        topics = list(p['topics'])
        unknown = [t for t in topics if t not in RIG_TOPICS]
        if unknown:
            raise ConfigError(f'{self.get_name()}: unknown topics {unknown}; known: '
                              f'{list(RIG_TOPICS)}')
        self._linger = p['linger_s']
        self._clock_ns: int | None = None
        self._finished_at: float | None = None
        self.forwarded = 0
        try:
            latched = {t: topic_qos(t).depth for t in topics
                       if topic_qos(t).durability == DurabilityPolicy.TRANSIENT_LOCAL}
            self._server = _Server(p['host'], int(p['port']), 'xytable', channels(topics),
                                   latched)
        except OSError as exc:
            raise ConfigError(f'{self.get_name()}: cannot serve on {p["host"]}:{p["port"]} '
                              f'({exc}); choose another port (--live PORT, -p port:=...)') from None
        encoder = absolute(ENCODER_TOPIC)
        for topic in topics:
            self.create_subscription(MSG_CLASSES[RIG_TOPICS[topic]], topic,
                                     self._forwarder(topic, topic == CLOCK_TOPIC,
                                                     topic == encoder),
                                     topic_qos(topic), raw=True)
        self.create_timer(0.1, self._watch)
        self.get_logger().info(f'live view on ws://{p["host"]}:{p["port"]} '
                               f'(Foxglove WebSocket, {len(topics)} topics)')

    def _forwarder(self, topic: str, is_clock: bool, is_encoder: bool):
        def forward(raw: bytes) -> None:
            if is_clock:
                self._clock_ns = stamp_ns(raw)
            if is_encoder and self._finished_at is None and \
                    encoder_sample(raw)[1] == ENCODER_FINISHED:
                self._finished_at = time.monotonic()
            # lockstep: the sample clock; realtime (no /clock): the reception time
            self._server.send(topic, self._clock_ns if self._clock_ns is not None
                              else time.time_ns(), raw, is_clock)
            self.forwarded += 1
        return forward

    def _watch(self) -> None:
        if self._server.error is not None:
            raise RuntimeError(f'the Foxglove WebSocket server failed: {self._server.error}')
        if self._finished_at is not None and time.monotonic() - self._finished_at > self._linger:
            self.done = True

    def safe_stop(self) -> None:
        self._server.close()


def main(args=None) -> int:
    """Entry point of ``ros2 run xytable_bag live_node``."""
    return run_node(LiveViewNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
