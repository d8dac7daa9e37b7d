"""Tunable parameters of a running node: set with ``ros2 param set`` (the parameter services),
applied at the node's next sample boundary, and recorded.

A node's schema marks each parameter tunable or fixed (:class:`xytable_contract.params.Param`
``tunable``). A fixed one is declared read-only (:func:`node_utils.declare_param`), so ROS
refuses its set before any of this is asked. A set of tunable ones is

1. checked, each value with its schema entry's own check (type, finite, range, choices) and
   the set as a whole with the node's ``validate`` (the same check as at start-up, on the
   values in effect with these changes: ValueError naming the culprit); a refusal is ROS's
   unsuccessful answer with that message, and the value stays;
2. queued: the node takes the queue (:meth:`LiveParameters.take`) at a sample boundary,
   before it handles a sample, never in the middle of one;
3. recorded once applied (:meth:`LiveParameters.applied`): logged, and published on
   ``parameter_changes`` (xytable_msgs/ParameterChange, transient local) with the first sample
   whose handling used it, which the recorder writes to the bag and the analysis shows.
"""
from __future__ import annotations

import threading
from typing import Any, Callable, Iterable, Mapping

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from xytable_contract.params import Param
from xytable_msgs.msg import ParameterChange

from xytable_common.qos import PARAMETER_CHANGES_QOS
from xytable_contract.topics import PARAMETER_CHANGES_TOPIC
from xytable_common.node_utils import plain_value


def _text(value: Any) -> str:
    """A value as the YAML that ``ros2 param set`` takes."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(_text(v) for v in value) + ']'
    return repr(value) if isinstance(value, float) else str(value)


class LiveParameters:
    """The tunable parameters of ``node``: checked when set, queued, applied by the node."""

    def __init__(self, node: Node, schema: Iterable[Param], values: Mapping[str, Any],
                 validate: Callable[[dict], None]) -> None:
        self._node = node
        self._tunable = {p.name: p for p in schema if p.tunable}
        self.values = {n: values[n] for n in self._tunable}   # the values in effect
        self._queued: dict[str, Any] = {}
        self._lock = threading.Lock()
        self._validate = validate
        self.pending = False           # a change is queued (the node's per-sample check)
        self.applied_count = 0
        self._pub = node.create_publisher(ParameterChange, PARAMETER_CHANGES_TOPIC,
                                          PARAMETER_CHANGES_QOS)
        node.add_on_set_parameters_callback(self._on_set)

    @property
    def names(self) -> list[str]:
        return sorted(self._tunable)

    def _on_set(self, params) -> SetParametersResult:
        changes = {}
        for p in params:
            spec = self._tunable.get(p.name)
            if spec is None:        # rclpy's own (use_sim_time); the fixed ones are read-only
                continue
            try:
                changes[p.name] = spec.check(self._node.get_name(), plain_value(p.value))
            except ValueError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        if not changes:
            return SetParametersResult(successful=True)
        with self._lock:
            proposed = {**self._queued, **changes}
        try:
            self._validate(proposed)
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=f'{self._node.get_name()}: {exc}')
        with self._lock:
            self._queued.update(changes)
            self.pending = True
        return SetParametersResult(successful=True, reason='applied from the next sample')

    def queued(self) -> dict[str, Any]:
        """The changes set and not yet applied (for a validation of further ones)."""
        with self._lock:
            return dict(self._queued)

    def take(self) -> dict[str, Any]:
        """The queued changes, emptied: the node applies them now (a sample boundary)."""
        with self._lock:
            taken, self._queued = self._queued, {}
            self.pending = False
        return taken

    def applied(self, changes: Mapping[str, Any], sample: int, stamp_ns: int) -> None:
        """The node applied ``changes`` from ``sample`` (at ``stamp_ns`` on the sample clock):
        log and record each."""
        for name, value in changes.items():
            previous = self.values.get(name)
            self.values[name] = value
            self.applied_count += 1
            msg = ParameterChange(sample=int(sample), node=self._node.get_fully_qualified_name(),
                                  name=name, value=_text(value), previous=_text(previous))
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(stamp_ns), 1_000_000_000)
            msg.header.frame_id = ''
            self._pub.publish(msg)
            self._node.get_logger().info(f'parameter {name} = {_text(value)} (was '
                                         f'{_text(previous)}) from sample {sample}')
