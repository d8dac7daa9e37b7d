"""ROS 2 node streaming the eq. (8) reference (``ros2 run xytable_control trajectory_node``).

Publishes ``trajectory/reference`` (ReferenceChunk, RELIABLE + TRANSIENT_LOCAL) ahead of the
sample clock: at start the first ``lookahead_s``, then as far as the controller asks on
``trajectory/request`` (std_msgs/UInt64, a sample index; the controller asks every few dozen
samples for its reference horizon). The controller therefore holds the reference of the sample
it computes without a request/reply per sample, in lockstep and in real time, and this node
does no work per sample. A request of REFERENCE_DONE ends the node.

``trajectory/path`` (nav_msgs/Path, TRANSIENT_LOCAL) is the whole reference once, at start,
for tools that know only the standard types: every n-th sample's position (at most
``path_poses_max`` poses), each stamped with its time from sample 0.

The requests are served by the node's HotPath (xytable_common.hot_path), every request
queued at a wake-up at once, acting on the newest. Composed with the other nodes in one
process (``rig_container``) the executor has its turn only every 50 ms: as an executor
subscription the requests waited for it, the controller for its reference, and lockstep at
200 Hz ran at the horizon's 200 samples a turn (4000 samples/s, the rig's loop idle 75 % of
the time); before that, at one request a turn, the horizon shrank to the controller's sample.
"""
from __future__ import annotations

import time

import numpy as np
from rclpy.node import Node
from xytable_common.qos import REFERENCE_QOS, RUN_END_QOS, STREAM_QOS
from xytable_contract.topics import (PATH_TOPIC, REFERENCE_DONE, REFERENCE_REQUEST_TOPIC,
                                     REFERENCE_TOPIC)
from xytable_common.hot_path import HOUSEKEEPING_S, HotPath
from xytable_common.node_utils import ConfigError, declare_schema
from xytable_contract.params import sample_period_s
from xytable_common.runner import run_node
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from std_msgs.msg import UInt64
from xytable_msgs.msg import ReferenceChunk

from xytable_control import conversions
from xytable_control.compiled import numba_available
from xytable_control.schemas import trajectory_schema
from xytable_control.settings import trajectory_params_from_params
from xytable_control.trajectory import reference_at, total_samples


ACK_WAIT_S = 3.0        # at the end: how long to wait for the chunks' acknowledgements [s]


class TrajectoryNode(Node):
    """Streams the reference in chunks ahead of the rig."""

    def __init__(self) -> None:
        super().__init__('xytable_trajectory')
        self.done = False
        p = declare_schema(self, trajectory_schema())
        try:
            self._traj = trajectory_params_from_params(p)
        except ValueError as exc:
            raise ConfigError(f'{self.get_name()}: {exc}') from None
        self._dt = sample_period_s(p['sample_rate_hz'])
        self._period_ns = int(round(1e9 * self._dt))
        self._chunk = int(p['chunk_samples'])
        self._lookahead = int(round(p['lookahead_s'] / self._dt))
        self._total = total_samples(self._traj, self._dt)
        self._next = 0
        self._kernel_params = None           # the compiled reference, where numba is present
        if numba_available():
            from xytable_control.trajectory_kernel import pack_params
            self._kernel_params = pack_params(self._traj)
        self._pub = self.create_publisher(ReferenceChunk, REFERENCE_TOPIC,
                                          REFERENCE_QOS)
        self.hot_path = HotPath(self, housekeeping_s=HOUSEKEEPING_S)
        self._req_sub = self.hot_path.subscribe(UInt64, REFERENCE_REQUEST_TOPIC,
                                                self._on_requests, STREAM_QOS, batch=True)
        self._publish_until(self._lookahead)
        self._path_pub = self.create_publisher(Path, PATH_TOPIC, RUN_END_QOS)
        self._path_pub.publish(self._path(p['frame_id'], int(p['path_poses_max'])))
        self.get_logger().info(
            f'{self._traj.cycles} cycles of {self._traj.cycle_s:g} s, {self._total} samples at '
            f'{1.0 / self._dt:g} Hz ({self._traj.duration_s:.2f} s with run-in and hold)')

    def _path(self, frame: str, poses_max: int) -> Path:
        """The reference's positions, every n-th sample, as a nav_msgs/Path."""
        path = Path()
        path.header.frame_id = frame
        every = max(1, -(-self._total // poses_max))
        for k in list(range(0, self._total, every))[:poses_max]:
            pose = PoseStamped()
            pose.header.frame_id = frame
            pose.header.stamp.sec, pose.header.stamp.nanosec = divmod(k * self._period_ns,
                                                                      1_000_000_000)
            pose.pose.position.x, pose.pose.position.y = reference_at(self._traj,
                                                                      k * self._dt).position
            pose.pose.orientation.w = 1.0
            path.poses.append(pose)
        return path

    def _publish_until(self, horizon: int) -> None:
        while self._next < min(horizon, self._total):
            first = self._next
            last = min(first + self._chunk, self._total)
            # serialised here (conversions.reference_samples_cdr), not as rosidl messages
            self._pub.publish(conversions.reference_samples_cdr(
                first, self._samples(first, last), self._period_ns, self._total,
                first * self._period_ns))
            self._next = last

    def _samples(self, first: int, last: int) -> np.ndarray:
        """The reference of samples first .. last - 1 (REFERENCE_SAMPLE_CDR): the numba
        kernel where numba is present (trajectory_kernel.py, bit-identical), else
        trajectory.reference_at sample by sample."""
        if self._kernel_params is None:
            return conversions.reference_array(
                [reference_at(self._traj, k * self._dt) for k in range(first, last)])
        from xytable_control.trajectory_kernel import reference_rows
        n = last - first
        pos, vel, acc = np.empty((n, 2)), np.empty((n, 2)), np.empty((n, 2))
        phase, cycle = np.empty(n, np.int64), np.empty(n, np.int64)
        reference_rows(self._kernel_params, first, self._dt, pos, vel, acc, phase, cycle)
        arr = np.zeros(n, conversions.REFERENCE_SAMPLE_CDR)
        arr['position'], arr['velocity'], arr['acceleration'] = pos, vel, acc
        arr['phase'], arr['cycle'] = phase, cycle
        return arr

    def _on_requests(self, taken: list) -> None:
        """The requests of one wake-up, [(UInt64, info)]: the newest is served; REFERENCE_DONE
        (the largest UInt64) wins."""
        request = max(int(msg.data) for msg, _info in taken)
        if request == REFERENCE_DONE:
            # A writer that goes away drops what its readers have not acknowledged: a recorder
            # behind on a loaded machine lost the last chunks (750 of 6,251 samples at 1 kHz).
            # Waited in short slices, so that a SIGINT of the supervisor is not held up (one
            # long wait outlived its 15 s grace in a coast-down run and was killed).
            from rclpy.duration import Duration
            if not self.done:
                deadline = time.monotonic() + ACK_WAIT_S
                while not self._pub.wait_for_all_acked(Duration(seconds=0.1)):
                    if time.monotonic() > deadline:
                        self.get_logger().warn('reference chunks not acknowledged by every '
                                               f'subscriber within {ACK_WAIT_S:g} s; ending anyway')
                        break
            self.done = True
            return
        self._publish_until(request + 1)


def main(args=None) -> int:
    """Entry point of ``ros2 run xytable_control trajectory_node``."""
    return run_node(TrajectoryNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
