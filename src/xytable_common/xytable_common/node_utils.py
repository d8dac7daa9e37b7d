"""Helpers for the xytable nodes: declared, documented, range-checked parameters; diagnostics;
and a uniform ``main()`` that turns configuration errors into one clear line and exit code 2."""
from __future__ import annotations

import os
import sys
import time
from typing import Any, Sequence

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from xytable_contract.params import Param

EXIT_CONFIG_ERROR = 2
EXIT_RUNTIME_FAULT = 3


class ConfigError(Exception):
    """A parameter or configuration file is invalid; the message names it and the fix."""


def declare(node: Node, name: str, default: Any, description: str,
            low: float | None = None, high: float | None = None,
            choices: Sequence[str] | None = None) -> Any:
    """Declare a parameter with a description (stating its unit) and an allowed range.

    Returns the value. Raises :class:`ConfigError` naming the parameter, its value and the
    allowed range when an override is out of range, of the wrong type, or not finite.
    """
    return declare_param(node, Param(name, default, description, low, high,
                                     tuple(choices) if choices else None))


def declare_param(node: Node, param: Param) -> Any:
    """Declare one parameter of a schema (:class:`xytable_contract.params.Param`).

    A parameter fixed for a run (not ``tunable``) is ``read_only``: a set after start-up
    (``ros2 param set``, the parameter services) is refused by ROS itself, with "Trying to set
    a read-only parameter", instead of being answered as successful and not applied. A tunable
    one is settable; the node checks, applies and records a set (:mod:`live_params`).
    Overrides at start-up (``--ros-args -p``, parameter files, launch) are taken for both."""
    desc = ParameterDescriptor(description=param.description, read_only=not param.tunable)
    default, low, high = param.default, param.low, param.high
    if low is not None and high is not None and not isinstance(default, bool):
        if isinstance(default, int):
            desc.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=0)]
        elif isinstance(default, float):
            desc.floating_point_range = [FloatingPointRange(from_value=float(low),
                                                            to_value=float(high), step=0.0)]
    try:
        value = node.declare_parameter(param.name, default, desc).value
    except Exception as exc:  # noqa: BLE001 - rclpy raises several types for a bad override
        raise ConfigError(f'{node.get_name()}: parameter {param.name!r} rejected ({_short(exc)}); '
                          f'allowed: {param.allowed()}; {param.description}') from None
    try:
        return param.check(node.get_name(), plain_value(value))
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


def plain_value(value: Any) -> Any:
    """A parameter value as Python: array parameters come as tuples or array.array."""
    if hasattr(value, '__len__') and not isinstance(value, (str, list)):
        return list(value)
    return value


def declare_schema(node: Node, schema: Sequence[Param]) -> dict[str, Any]:
    """Declare every parameter of a schema; {name: value}."""
    return {p.name: declare_param(node, p) for p in schema}


def _short(exc: Exception) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


class Throttle:
    """At most one True per period: guards per-sample log calls.

    rclpy's own ``throttle_duration_sec`` inspects the caller's frame on every call, even a
    suppressed one (~100 us), which a 1 kHz loop cannot afford; this check costs a clock read.
    """

    def __init__(self, period_s: float = 1.0) -> None:
        self.period_s = period_s
        self._next = 0.0

    def __call__(self) -> bool:
        now = time.monotonic()
        if now < self._next:
            return False
        self._next = now + self.period_s
        return True


def parse_subscriber_waits(entries) -> list[tuple[str, int]]:
    """``wait_for_subscribers`` entries "topic=count" -> [(topic, count)] (ConfigError if bad)."""
    waits = []
    for item in entries:
        if not item:
            continue
        topic, _, count = item.partition('=')
        if not topic or not count.isdigit():
            raise ConfigError(f'parameter wait_for_subscribers entry {item!r}: expected '
                              'topic=count, e.g. controller/state=1')
        waits.append((topic, int(count)))
    return waits


def diagnostic_status(name: str, hardware_id: str, level: int, message: str,
                      values: dict[str, Any]) -> DiagnosticStatus:
    """Build a DiagnosticStatus with stringified key/values."""
    return DiagnosticStatus(
        level=bytes([level]) if isinstance(level, int) else level, name=name,
        message=message, hardware_id=hardware_id,
        values=[KeyValue(key=str(k), value=str(v)) for k, v in values.items()])


def log_info(node: Node, message: str) -> None:
    """Log through the node, or to stderr once the context is shut down (Ctrl-C)."""
    try:
        if rclpy.ok(context=node.context):
            node.get_logger().info(message)
            return
    except Exception:  # noqa: BLE001 - fall through to stderr
        pass
    print(f'[INFO] [{node.get_name()}]: {message}', file=sys.stderr, flush=True)


def make_executor(kind: str | None = None):
    """The executor of the nodes.

    Default: the SingleThreadedExecutor. ``XYTABLE_EXECUTOR=events`` selects rclpy's
    experimental EventsExecutor, measured about 2x faster in the lockstep graph
    (BENCHMARKS.md) but not the default: in this rclpy build it hangs on waits without a
    timeout (run_node always gives one), and it can stop firing a timer and lose messages
    of low-rate topics.
    """
    if (kind or os.environ.get('XYTABLE_EXECUTOR', 'single')) == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    return SingleThreadedExecutor()



def publish_raw(publisher, data: bytes) -> None:
    """Publish serialised bytes on the sample path: rclpy's Publisher.publish first tests the
    message against the rosidl class (a metaclass isinstance, ~1 us a message here), then
    does this."""
    handle = publisher.handle
    with handle:
        handle.publish_raw(data)
