"""Helpers for the xytable nodes: declared, documented, range-checked parameters; diagnostics;
and a uniform ``main()`` that turns configuration errors into one clear line and exit code 2."""
from __future__ import annotations

import gc
import math
import os
import signal
import sys
import time
from typing import Any, Callable, Sequence

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
import rclpy
from rclpy.callback_groups import CallbackGroup
from xytable_common.scheduling import apply_realtime_scheduling  # noqa: F401 (re-exported)
from rclpy.executors import (ExternalShutdownException, ShutdownException,
                             SingleThreadedExecutor, TimeoutException)
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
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
    """Declare one parameter of a schema (:class:`xytable_contract.params.Param`)."""
    desc = ParameterDescriptor(description=param.description)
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
        return param.check(node.get_name(), list(value) if isinstance(value, tuple) or (
            hasattr(value, '__len__') and not isinstance(value, (str, list))) else value)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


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
    timeout (run_node always gives one), and in our runs it occasionally stopped firing a
    timer and lost messages of low-rate topics.
    """
    if (kind or os.environ.get('XYTABLE_EXECUTOR', 'single')) == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    return SingleThreadedExecutor()


class _Unserved(CallbackGroup):
    """A callback group that no executor serves: its subscriptions belong to a HotPath."""

    def can_execute(self, entity) -> bool:
        return False

    def beginning_execution(self, entity) -> bool:
        return False

    def ending_execution(self, entity) -> None:
        pass


def _never_called(_msg) -> None:   # pragma: no cover - the HotPath takes these messages
    raise AssertionError('a HotPath subscription was served by an executor')


class HotPath:
    """The sample path of a node, served without the executor.

    rclpy's executors rebuild their wait set from every entity of the node (parameter
    services, QoS event handlers, timers, subscriptions) in Python for each callback they run:
    measured here, about 0.25 ms a callback, so the emulator spent 88 % of a core at 1 kHz and
    setpoints came late. A HotPath's subscriptions sit in a callback group no executor serves;
    it waits on them directly (the way rclpy's own ``wait_for_message`` does), takes every
    queued message with its MessageInfo and calls ``handler(msg, info)``; an optional deadline
    (the next sample instant of a real-time clock) wakes it on time. Everything else of the
    node (parameters, services, diagnostics and watchdog timers) is served by the executor
    every ``housekeeping_s``, and never when a deadline is closer than its margin.

    The HotPaths of several nodes in one process (the composed rig) are absorbed into one,
    which then serves all of them in one thread.
    """

    def __init__(self, node: Node, housekeeping_s: float = 0.01, margin_s: float = 0.0004,
                 max_callbacks: int = 16) -> None:
        self._node = node
        self._context = node.context
        self._group = _Unserved()
        self._entries: list = []        # (node, handle, msg_type, raw, handler)
        self._deadlines: list = []      # (node, deadline(), on_deadline(), margin [s])
        self._wait_set = None
        self._housekeeping_s = housekeeping_s
        self._margin_s = margin_s
        self._max_callbacks = max_callbacks
        self._next_housekeeping = 0.0

    def subscribe(self, msg_type, topic: str, handler: Callable[[Any, dict], None], qos,
                  raw: bool = False):
        """A subscription of the sample path: ``handler(msg, message_info)`` per message."""
        sub = self._node.create_subscription(msg_type, topic, _never_called, qos,
                                             callback_group=self._group, raw=raw)
        self._entries.append((self._node, sub.handle, sub.msg_type, raw, handler))
        self._wait_set = None
        return sub

    def set_deadline(self, deadline: Callable[[], float | None],
                     on_deadline: Callable[[], None]) -> None:
        """``deadline()``: the next time.monotonic() instant to act at (None: none);
        ``on_deadline()`` is called once it has passed."""
        self._deadlines = [d for d in self._deadlines if d[0] is not self._node]
        self._deadlines.append((self._node, deadline, on_deadline, self._margin_s))

    def absorb(self, other: 'HotPath') -> None:
        """Serve ``other``'s subscriptions and deadline too (nodes of one process)."""
        self._entries += other._entries
        self._deadlines += other._deadlines
        self._wait_set = None

    def drop(self, node: Node) -> None:
        """Stop serving a node (it is done and about to be destroyed)."""
        self._entries = [e for e in self._entries if e[0] is not node]
        self._deadlines = [d for d in self._deadlines if d[0] is not node]
        self._wait_set = None

    def _next_deadline(self) -> tuple[float | None, float]:
        best, margin = None, 0.0
        for _node, deadline, _cb, m in self._deadlines:
            t = deadline()
            if t is not None and (best is None or t < best):
                best, margin = t, m
        return best, margin

    def _housekeeping(self, executor) -> None:
        for _ in range(self._max_callbacks):
            try:
                handler, _entity, _node = executor.wait_for_ready_callbacks(timeout_sec=0)
            except (TimeoutException, ShutdownException):
                return
            handler()
            if handler.exception() is not None:
                raise handler.exception()

    def spin_once(self, executor, timeout_s: float = 0.1) -> None:
        """Serve what is due: housekeeping, arrived messages, passed deadlines."""
        now = time.monotonic()
        deadline, margin = self._next_deadline()
        if now >= self._next_housekeeping and (deadline is None or deadline - now > margin):
            self._next_housekeeping = now + self._housekeeping_s
            self._housekeeping(executor)
            now = time.monotonic()
            deadline, margin = self._next_deadline()
        wake = min(now + timeout_s, self._next_housekeeping)
        if deadline is not None:
            wake = min(wake, deadline)
        if not self._entries:                 # e.g. the nodes with subscriptions are done
            time.sleep(max(0.0, wake - now))
            return
        ws = self._wait_set
        if ws is None:
            ws = self._wait_set = _rclpy.WaitSet(len(self._entries), 0, 0, 0, 0, 0,
                                                 self._context.handle)
        ws.clear_entities()
        for entry in self._entries:
            ws.add_subscription(entry[1])
        ws.wait(max(0, int((wake - now) * 1e9)))
        ready = ws.get_ready_entities('subscription')
        if ready:
            for _node, handle, msg_type, raw, handler in self._entries:
                if handle.pointer in ready:
                    with handle:
                        while True:
                            taken = handle.take_message(msg_type, raw)
                            if taken is None:
                                break
                            handler(*taken)
        if self._deadlines:
            now = time.monotonic()
            for _node, deadline_fn, on_deadline, _m in self._deadlines:
                t = deadline_fn()
                if t is not None and now >= t:
                    on_deadline()


def _profiler(node: Node):
    """cProfile of the spin loop when XYTABLE_PROFILE_DIR is set (a <node name>.prof there)."""
    if not os.environ.get('XYTABLE_PROFILE_DIR'):
        return None
    import cProfile
    profiler = cProfile.Profile(time.process_time)
    profiler.enable()
    return profiler


def run_node(make_node: Callable[[], Node], args: Sequence[str] | None = None,
             executor_kind: str | None = None) -> int:
    """Initialise rclpy, build the node and spin it until it says it is done.

    The node may define ``done`` (bool attribute), ``exit_code`` (int), ``safe_stop()``
    (called on every way out: end of run, Ctrl-C, SIGTERM, exception) and ``hot_path`` (a
    :class:`HotPath`). ``executor_kind`` ('events' | 'single') overrides the default executor
    of a node without a HotPath. A :class:`ConfigError` raised while building the node is
    printed as one line and gives exit code 2, before anything moves.
    """
    return run_nodes([make_node], args, executor_kind)


def run_nodes(makers: Sequence[Callable[[], Node]], args: Sequence[str] | None = None,
              executor_kind: str | None = None) -> int:
    """Several nodes in one process on one executor (a composed graph; one node: run_node).

    Nodes are built in the order given and stopped in the reverse order (for the rig: the
    hardware first, the recorder last). A node that is done is stopped and destroyed while
    the others go on; the process ends when all are done, with the first non-zero exit code
    of the nodes (in stopping order), else 0.
    """
    # Our own SIGINT/SIGTERM handling: the loop below ends at the next spin timeout (0.1 s)
    # whatever the executor does with signals, and safe_stop() runs with the context alive.
    from rclpy.signals import SignalHandlerOptions
    scheduling = apply_realtime_scheduling()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = {'signal': None}

    def on_signal(signum, _frame):
        stop['signal'] = signum
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on_signal)
    nodes: list[Node] = []
    live: list[Node] = []
    names: dict[int, str] = {}
    codes: dict[str, int] = {}
    executor = None
    profiler = None
    try:
        try:
            for make in makers:
                nodes.append(make())
        except ConfigError as exc:
            print(f'[ERROR] {exc}', file=sys.stderr, flush=True)
            live = list(nodes)               # those already built are stopped
            codes['config'] = EXIT_CONFIG_ERROR
            return EXIT_CONFIG_ERROR
        live = list(nodes)
        names = {id(n): n.get_name() for n in nodes}
        if scheduling:
            nodes[0].get_logger().info(f'scheduling: {scheduling}')
        # Garbage collection out of the sample loop: everything built at start-up (rclpy,
        # numpy, message classes, the nodes) goes to the permanent generation, so the
        # collections during the run only walk the young objects of the sample path.
        gc.collect()
        gc.freeze()
        paths = [n.hot_path for n in nodes if getattr(n, 'hot_path', None) is not None]
        hot = paths[0] if paths else None
        for other in paths[1:]:
            hot.absorb(other)
        # With a HotPath the executor serves only the housekeeping, and is the
        # SingleThreadedExecutor, whose documented wait_for_ready_callbacks() skips the
        # HotPath's callback group (the EventsExecutor dispatches from C++ and is not relied
        # on to).
        executor = SingleThreadedExecutor() if hot is not None or len(nodes) > 1 \
            else make_executor(executor_kind)
        for n in nodes:
            executor.add_node(n)
        profiler = _profiler(nodes[0])
        first_name = names[id(nodes[0])]
        while rclpy.ok() and live and stop['signal'] is None:
            if hot is not None:
                hot.spin_once(executor, timeout_s=0.1)
            else:
                executor.spin_once(timeout_sec=0.1)
            for n in [n for n in live if getattr(n, 'done', False)]:
                live.remove(n)
                codes[names[id(n)]] = int(getattr(n, 'exit_code', 0))
                if len(nodes) > 1:          # the others go on without it
                    if hot is not None:
                        hot.drop(n)
                    executor.remove_node(n)
                    _stop_node(n)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if profiler is not None:
            profiler.disable()
            profiler.dump_stats(os.path.join(os.environ['XYTABLE_PROFILE_DIR'],
                                             f'{first_name if len(nodes) == 1 else "rig"}.prof'))
        for n in reversed(nodes):
            if n in live or len(nodes) == 1:
                codes.setdefault(names.get(id(n), '?'), int(getattr(n, 'exit_code', 0)))
                _stop_node(n)
        if rclpy.ok():
            rclpy.shutdown()
    for n in reversed(nodes):
        if codes.get(names.get(id(n)), 0):
            return codes[names[id(n)]]
    return codes.get('config', 0)


def _stop_node(node: Node) -> None:
    stop = getattr(node, 'safe_stop', None)
    if stop is not None:
        try:
            stop()
        except Exception as exc:  # noqa: BLE001 - report, keep shutting down
            print(f'[ERROR] {node.get_name()}: safe_stop failed: {exc}', file=sys.stderr,
                  flush=True)
    node.destroy_node()
