"""ROS 2 node publishing a recorded bag back onto its topics, with its timing and /clock.

``ros2 run xytable_bag replay_node --ros-args -p bag_path:=runs/x [-p rate:=2.0] [-p loop:=true]``

Messages are published as the raw CDR bytes stored in the bag (no re-serialisation), on
publishers of the recorded types and QoS, paced by their log times divided by ``rate``.
/clock is published from the log times (unless a /clock was recorded, which is then replayed
as is), so nodes with ``use_sim_time`` follow the bag's sample clock.
"""
from __future__ import annotations

import time

from rclpy.node import Node
from rosbags.highlevel import AnyReader
from rosgraph_msgs.msg import Clock
from xytable_common.qos import CLOCK_QOS
from xytable_contract.topics import CLOCK_TOPIC
from xytable_common.node_utils import ConfigError, declare, log_info
from xytable_common.runner import run_node

from xytable_bag.rig_io import MSG_CLASSES, topic_qos


class ReplayNode(Node):
    """Publishes a bag's messages with their original timing."""

    def __init__(self) -> None:
        super().__init__('xytable_replay')
        self.done = False
        self.exit_code = 0
        path = declare(self, 'bag_path', '', 'bag directory or .mcap file to replay')
        self._rate = declare(self, 'rate', 1.0, 'playback speed factor [-]', 0.01, 1000.0)
        self._loop = declare(self, 'loop', False, 'repeat the bag forever')
        topics = declare(self, 'topics', [''], 'topics to replay ([""] = all)')
        self._wait = declare(self, 'wait_for_subscribers_s', 1.0,
                             'wait this long before playing (wall) [s]; with '
                             'wait_for_subscribers, the longest wait for them', 0.0, 600.0)
        self._wait_subs = declare(self, 'wait_for_subscribers', 0,
                                  'play once every replayed topic has this many subscribers '
                                  '(0: just wait wait_for_subscribers_s)', 0, 1000)
        if not path:
            raise ConfigError('xytable_replay: parameter bag_path is empty; give a bag directory')
        try:
            reader = AnyReader([__import__('pathlib').Path(path)])
            reader.open()
        except Exception as exc:  # noqa: BLE001 - rosbags raises several error types
            raise ConfigError(f'xytable_replay: cannot open bag {path}: {exc}. If the recorder '
                              f'was killed, run ./xytable repair {path}') from None
        wanted = [t for t in topics if t]
        self._conns = [c for c in reader.connections if not wanted or c.topic in wanted]
        unknown = [c.msgtype for c in self._conns if c.msgtype not in MSG_CLASSES]
        if unknown:
            raise ConfigError(f'xytable_replay: no message classes for {sorted(set(unknown))}')
        self._reader = reader
        self._pubs = {}
        for c in self._conns:
            if c.topic not in self._pubs:
                self._pubs[c.topic] = self.create_publisher(MSG_CLASSES[c.msgtype], c.topic,
                                                            topic_qos(c.topic))
        self._has_clock = any(c.topic == CLOCK_TOPIC for c in self._conns)
        self._clock_pub = None if self._has_clock else self.create_publisher(
            Clock, CLOCK_TOPIC, CLOCK_QOS)
        self.published = 0
        self._start = time.monotonic()
        from rclpy.clock import Clock as RclClock, ClockType
        self.create_timer(0.001, self._tick, clock=RclClock(clock_type=ClockType.STEADY_TIME))
        self._iter = None
        self._t0_bag = None
        self._t0_wall = None
        self._pending = None
        log_info(self, f'replaying {sum(c.msgcount for c in self._conns)} messages on '
                       f'{len(self._pubs)} topics from {path} at {self._rate:g}x')

    def _restart(self) -> None:
        self._iter = self._reader.messages(connections=self._conns)
        self._t0_bag = None
        self._pending = None

    def _tick(self) -> None:
        if self._iter is None:
            waited = time.monotonic() - self._start
            if self._wait_subs:
                short = [t for t, p in self._pubs.items()
                         if p.get_subscription_count() < self._wait_subs]
                if short and waited < self._wait:
                    return
                if short:
                    self.get_logger().warn(f'playing without {self._wait_subs} subscriber(s) on '
                                           f'{short} after {self._wait:g} s')
            elif waited < self._wait:
                return
            self._restart()
        now = time.monotonic()
        while True:
            if self._pending is None:
                try:
                    self._pending = next(self._iter)
                except StopIteration:
                    if self._loop:
                        self._restart()
                        continue
                    # A writer that goes away drops what its readers have not acknowledged:
                    # stay until they have (bounded), so a subscriber gets the whole bag.
                    from rclpy.duration import Duration
                    pubs = list(self._pubs.values()) + ([self._clock_pub] if self._clock_pub else [])
                    acked = all(p.wait_for_all_acked(Duration(seconds=10.0)) for p in pubs)
                    log_info(self, f'replay finished: {self.published} messages'
                                   + ('' if acked else ' (not all acknowledged within 10 s)'))
                    self.done = True
                    return
            conn, t_ns, raw = self._pending
            if self._t0_bag is None:
                self._t0_bag, self._t0_wall = t_ns, now
            due = self._t0_wall + (t_ns - self._t0_bag) * 1e-9 / self._rate
            if due > now:
                return
            if self._clock_pub is not None:
                clk = Clock()
                clk.clock.sec, clk.clock.nanosec = divmod(t_ns, 1_000_000_000)
                self._clock_pub.publish(clk)
            self._pubs[conn.topic].publish(bytes(raw))
            self.published += 1
            self._pending = None

    def safe_stop(self) -> None:
        """Close the bag."""
        self._reader.close()


def main(args=None) -> int:
    """Entry point of ``ros2 run xytable_bag replay_node``."""
    return run_node(ReplayNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
