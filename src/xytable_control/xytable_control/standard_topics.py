"""The controller's standard messages beside the contract's, for tools that know only the ROS
standard types (Foxglove, PlotJuggler, RViz): ``joint_states`` (sensor_msgs/JointState, the
axes ``x`` and ``y``: measured position [m], estimated velocity [m/s], applied force [N]),
``table/position`` (geometry_msgs/PointStamped, the measured position [m]) and
``trajectory/reference_point`` (geometry_msgs/PointStamped, the reference at the same sample
[m]). Every ``every``-th sample (the controller's ``standard_rate_hz``), so that a 1 kHz bag
does not double; stamped with the sample's time, in the controller's frame."""
from __future__ import annotations

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState
from xytable_common.qos import STREAM_QOS
from xytable_contract.topics import JOINT_STATES_TOPIC, POSITION_TOPIC, REFERENCE_POINT_TOPIC

AXES = ['x', 'y']


def decimation(sample_rate_hz: float, standard_rate_hz: float) -> int:
    """Every how many samples the standard topics are published (0: never)."""
    if standard_rate_hz <= 0.0:
        return 0
    return max(1, int(round(sample_rate_hz / standard_rate_hz)))


class StandardTopics:
    """The three decimated publishers; :meth:`publish` is called with every sample's output."""

    def __init__(self, node: Node, frame: str, every: int, da_gains: tuple[float, float]) -> None:
        qos = STREAM_QOS
        self.every = every
        self._frame = frame
        self._gains = da_gains                  # [DA counts / N] per axis
        self._joints = node.create_publisher(JointState, JOINT_STATES_TOPIC, qos)
        self._position = node.create_publisher(PointStamped, POSITION_TOPIC, qos)
        self._reference = node.create_publisher(PointStamped, REFERENCE_POINT_TOPIC,
                                                qos)

    def due(self, k: int) -> bool:
        return bool(self.every) and k % self.every == 0

    def publish(self, t_ns: int, measured, velocity, da, reference) -> None:
        """Sample at ``t_ns``: ``measured`` [m] and ``velocity`` [m/s] per axis, the DA command
        ``da`` applied from the next sample, ``reference`` [m] (None: no reference)."""
        sec, nanosec = divmod(int(t_ns), 1_000_000_000)
        stamp = Time(sec=sec, nanosec=nanosec)
        js = JointState(name=AXES, position=[float(v) for v in measured],
                        velocity=[float(v) for v in velocity],
                        effort=[float(d) / g for d, g in zip(da, self._gains)])
        js.header.stamp, js.header.frame_id = stamp, self._frame
        self._joints.publish(js)
        self._position.publish(self._point(stamp, measured))
        if reference is not None:
            self._reference.publish(self._point(stamp, reference))

    def _point(self, stamp: Time, xy) -> PointStamped:
        p = PointStamped()
        p.header.stamp, p.header.frame_id = stamp, self._frame
        p.point.x, p.point.y = float(xy[0]), float(xy[1])
        return p
