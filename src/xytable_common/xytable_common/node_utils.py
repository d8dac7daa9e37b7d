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
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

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
    desc = ParameterDescriptor(description=description)
    if low is not None and high is not None:
        if isinstance(default, bool):
            pass
        elif isinstance(default, int):
            desc.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=0)]
        elif isinstance(default, float):
            desc.floating_point_range = [FloatingPointRange(from_value=float(low),
                                                            to_value=float(high), step=0.0)]
    allowed = _allowed_text(low, high, choices)
    try:
        value = node.declare_parameter(name, default, desc).value
    except Exception as exc:  # noqa: BLE001 - rclpy raises several types for a bad override
        raise ConfigError(f'{node.get_name()}: parameter {name!r} rejected ({_short(exc)}); '
                          f'allowed: {allowed}; {description}') from None
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    _check(node.get_name(), name, value, low, high, choices, allowed, description)
    return value


def _short(exc: Exception) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def _allowed_text(low, high, choices) -> str:
    if choices:
        return ' | '.join(choices)
    if low is not None and high is not None:
        return f'[{low}, {high}]'
    return 'any value of the declared type'


def _check(node_name, name, value, low, high, choices, allowed, description) -> None:
    values = value if isinstance(value, (list, tuple)) or hasattr(value, '__len__') and not isinstance(value, str) else [value]
    for v in values:
        if isinstance(v, float) and not math.isfinite(v):
            raise ConfigError(f'{node_name}: parameter {name!r} = {value!r} is not finite; '
                              f'allowed: {allowed}; {description}')
        if low is not None and isinstance(v, (int, float)) and not isinstance(v, bool) and v < low:
            raise ConfigError(f'{node_name}: parameter {name!r} = {value!r} is out of range; '
                              f'allowed: {allowed}; {description}')
        if high is not None and isinstance(v, (int, float)) and not isinstance(v, bool) and v > high:
            raise ConfigError(f'{node_name}: parameter {name!r} = {value!r} is out of range; '
                              f'allowed: {allowed}; {description}')
    if choices and value not in choices:
        raise ConfigError(f'{node_name}: parameter {name!r} = {value!r} is not one of '
                          f'{allowed}; {description}')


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


def _profiler(node: Node):
    """cProfile of the spin loop when XYTABLE_PROFILE_DIR is set (a <node name>.prof there)."""
    if not os.environ.get('XYTABLE_PROFILE_DIR'):
        return None
    import cProfile
    profiler = cProfile.Profile(time.process_time)
    profiler.enable()
    return profiler


def apply_realtime_scheduling() -> str:
    """Real-time scheduling of this process from the environment, before rclpy starts.

    ``XYTABLE_RT_PRIORITY=N`` (1..99) selects SCHED_FIFO at priority N and
    ``XYTABLE_CPU=C`` pins the process to CPU C, as ``chrt -f N taskset -c C`` would. Applied
    before ``rclpy.init()`` so that the DDS threads created afterwards inherit it. Where the OS
    refuses (no privilege, no such CPU) the node runs on with a warning. Returns what was done.
    """
    done = []
    cpu = os.environ.get('XYTABLE_CPU', '')
    if cpu:
        try:
            os.sched_setaffinity(0, {int(cpu)})
            done.append(f'pinned to CPU {cpu}')
        except (OSError, ValueError) as exc:
            print(f'[WARN] XYTABLE_CPU={cpu}: not pinned ({exc})', file=sys.stderr, flush=True)
    prio = os.environ.get('XYTABLE_RT_PRIORITY', '')
    if prio:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(prio)))
            done.append(f'SCHED_FIFO priority {prio}')
        except (OSError, ValueError, AttributeError) as exc:
            print(f'[WARN] XYTABLE_RT_PRIORITY={prio}: normal scheduling ({exc}); run as root '
                  'or give the user an rtprio limit', file=sys.stderr, flush=True)
    return ', '.join(done)


def run_node(make_node: Callable[[], Node], args: Sequence[str] | None = None,
             executor_kind: str | None = None) -> int:
    """Initialise rclpy, build the node and spin it until it says it is done.

    The node may define ``done`` (bool attribute), ``exit_code`` (int) and ``safe_stop()``
    (called on every way out: end of run, Ctrl-C, SIGTERM, exception). ``executor_kind``
    ('events' | 'single') overrides the default executor for this node. A
    :class:`ConfigError` raised while building the node is printed as one line and gives
    exit code 2, before anything moves.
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
    node = None
    code = 0
    try:
        try:
            node = make_node()
        except ConfigError as exc:
            print(f'[ERROR] {exc}', file=sys.stderr, flush=True)
            return EXIT_CONFIG_ERROR
        if scheduling:
            node.get_logger().info(f'scheduling: {scheduling}')
        # Garbage collection out of the sample loop: everything built at start-up (rclpy,
        # numpy, message classes, the node) goes to the permanent generation, so the
        # collections during the run only walk the young objects of the sample path.
        gc.collect()
        gc.freeze()
        executor = make_executor(executor_kind)
        executor.add_node(node)
        profiler = _profiler(node)
        while rclpy.ok() and not getattr(node, 'done', False) and stop['signal'] is None:
            executor.spin_once(timeout_sec=0.1)
        if profiler is not None:
            profiler.disable()
            profiler.dump_stats(os.path.join(os.environ['XYTABLE_PROFILE_DIR'],
                                             f'{node.get_name()}.prof'))
        code = int(getattr(node, 'exit_code', 0))
    except (KeyboardInterrupt, ExternalShutdownException):
        code = int(getattr(node, 'exit_code', 0)) if node is not None else 0
    finally:
        if node is not None:
            stop = getattr(node, 'safe_stop', None)
            if stop is not None:
                try:
                    stop()
                except Exception as exc:  # noqa: BLE001 - report, keep shutting down
                    print(f'[ERROR] safe_stop failed: {exc}', file=sys.stderr, flush=True)
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return code
