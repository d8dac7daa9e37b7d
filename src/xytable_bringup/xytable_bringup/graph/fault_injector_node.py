"""Fault injection between controller and hardware: latency, jitter and dropped setpoints.

``ros2 run xytable_bringup fault_injector --ros-args -p delay_s:=0.002 -p jitter_s:=0.001
-p drop_probability:=0.01`` relays ``table/setpoint_raw`` to ``table/setpoint``; the controller
is remapped to publish on ``table/setpoint_raw`` (``./xytable run --inject ...`` does both).
Each setpoint is held for delay_s + U(0, jitter_s) (wall clock) or dropped with the given
probability. Counts are on /diagnostics.

``delay_s``, ``jitter_s`` and ``drop_probability`` are tunable during a run (``ros2 param
set``): a change applies from the next setpoint relayed and is recorded with its sample on
``parameter_changes`` (xytable_common.live_params).
"""
from __future__ import annotations

import heapq
import random
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from xytable_common.qos import DIAGNOSTICS_QOS, STREAM_QOS
from xytable_contract.topics import DIAGNOSTICS_TOPIC, SETPOINT_TOPIC
from xytable_common.live_params import LiveParameters
from xytable_common.node_utils import declare, declare_schema, diagnostic_status
from xytable_common.runner import run_node
from xytable_contract.params import Param
from xytable_msgs.msg import AmplifierSetpoint


INJECTOR_TUNABLES = [
    Param('delay_s', 0.0, 'added latency [s]', 0.0, 10.0, tunable=True),
    Param('jitter_s', 0.0, 'uniform extra latency up to [s]', 0.0, 10.0, tunable=True),
    Param('drop_probability', 0.0, 'probability to drop a setpoint', 0.0, 1.0, tunable=True),
]


class FaultInjectorNode(Node):
    """Relays setpoints with injected latency, jitter and drops."""

    def __init__(self) -> None:
        super().__init__('xytable_fault_injector')
        self.done = False
        p = declare_schema(self, INJECTOR_TUNABLES)
        self._delay, self._jitter, self._drop = p['delay_s'], p['jitter_s'], p['drop_probability']
        self._live = LiveParameters(self, INJECTOR_TUNABLES, p, lambda _changes: None)
        self._rng = random.Random(declare(self, 'seed', 0, 'injection seed', 0, 2**31 - 1))
        self._queue: list = []
        self._n = 0
        self.counts = {'relayed': 0, 'dropped': 0}
        self._pub = self.create_publisher(AmplifierSetpoint, SETPOINT_TOPIC,
                                          STREAM_QOS)
        self._diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC,
                                           DIAGNOSTICS_QOS)
        self.create_subscription(AmplifierSetpoint, SETPOINT_TOPIC + '_raw', self._on_sp,
                                 STREAM_QOS)
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.0002, self._release, clock=wall)
        self.create_timer(1.0, self._report, clock=wall)

    def _on_sp(self, msg: AmplifierSetpoint) -> None:
        if self._live.pending:          # a sample boundary: the settings for this setpoint on
            changes = self._live.take()
            self._delay = changes.get('delay_s', self._delay)
            self._jitter = changes.get('jitter_s', self._jitter)
            self._drop = changes.get('drop_probability', self._drop)
            stamp = msg.header.stamp
            self._live.applied(changes, msg.sample, stamp.sec * 1_000_000_000 + stamp.nanosec)
        if self._rng.random() < self._drop:
            self.counts['dropped'] += 1
            return
        due = time.monotonic() + self._delay + self._rng.uniform(0.0, self._jitter)
        self._n += 1
        heapq.heappush(self._queue, (due, self._n, msg))
        if self._delay == 0.0 and self._jitter == 0.0:
            self._release()

    def _release(self) -> None:
        now = time.monotonic()
        while self._queue and self._queue[0][0] <= now:
            _, _, msg = heapq.heappop(self._queue)
            self._pub.publish(msg)
            self.counts['relayed'] += 1

    def _report(self) -> None:
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [diagnostic_status('xytable_fault_injector', 'xytable', DiagnosticStatus.OK,
                                        'injecting', dict(self.counts, delay_s=self._delay,
                                                          jitter_s=self._jitter,
                                                          drop_probability=self._drop))]
        self._diag.publish(arr)


def main(args=None) -> int:
    """Entry point of ``ros2 run xytable_bringup fault_injector``."""
    return run_node(FaultInjectorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
