"""Running nodes: one (``run_node``) or several composed in one process (``run_nodes``), with
signals, garbage collection out of the sample loop, a profiler on request, and the safe stop
of every node on every way out."""
from __future__ import annotations

import faulthandler
import gc
import os
import signal
import sys
import time
from typing import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from xytable_common.node_utils import (ConfigError, EXIT_CONFIG_ERROR, make_executor)
from xytable_common.reply_gate import ReplyGate
from xytable_common.scheduling import apply_realtime_scheduling
from xytable_common.transport import use_transport_profile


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
    # `kill -USR1` prints every thread's stack to stderr (the node's log under ./xytable run):
    # the supervisor sends it to a node that ignored SIGINT and SIGTERM, before SIGKILL
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    scheduling = apply_realtime_scheduling()
    use_transport_profile()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    proc = _Process()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, proc.on_signal)
    try:
        if not proc.build(makers):
            return EXIT_CONFIG_ERROR
        proc.start(scheduling, executor_kind)
        proc.loop()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        proc.finish()
    return proc.exit_code()


CHECK_S = 0.005          # the loop's look at the context and at nodes that are done [s]


class _Process:
    """The nodes of one process, their sample path, executor and exit codes."""

    def __init__(self) -> None:
        self.nodes: list[Node] = []
        self.live: list[Node] = []
        self.names: dict[int, str] = {}
        self.codes: dict[str, int] = {}
        self.hot = None
        self.executor = None
        self.profiler = None
        self.signal = None

    def on_signal(self, signum, _frame) -> None:
        self.signal = signum

    def build(self, makers) -> bool:
        """Build the nodes in order; a configuration error is one line and exit code 2 (the
        nodes already built are stopped)."""
        try:
            for make in makers:
                self.nodes.append(make())
        except ConfigError as exc:
            print(f'[ERROR] {exc}', file=sys.stderr, flush=True)
            self.codes['config'] = EXIT_CONFIG_ERROR
            return False
        finally:
            self.live = list(self.nodes)
            self.names = {id(n): n.get_name() for n in self.nodes}
        return True

    def start(self, scheduling: str, executor_kind: str | None) -> None:
        """Garbage collection out of the loop, the sample paths joined, the executor."""
        if scheduling:
            self.nodes[0].get_logger().info(f'scheduling: {scheduling}')
        # Everything built at start-up (rclpy, numpy, message classes, the nodes) goes to the
        # permanent generation: the collections during the run walk only the young objects.
        gc.collect()
        gc.freeze()
        paths = [n.hot_path for n in self.nodes if getattr(n, 'hot_path', None) is not None]
        self.hot = paths[0] if paths else None
        for other in paths[1:]:
            self.hot.absorb(other)
        # With a HotPath the executor serves only the housekeeping, and is the
        # SingleThreadedExecutor, whose documented wait_for_ready_callbacks() skips the
        # HotPath's callback group (the EventsExecutor dispatches from C++ and is not relied
        # on to).
        self.executor = (SingleThreadedExecutor() if self.hot is not None or len(self.nodes) > 1
                         else make_executor(executor_kind))
        for n in self.nodes:
            # every service answer held until its client can take it: never a wait for a
            # new client's discovery on the sample path (xytable_common.reply_gate)
            n.reply_gate = ReplyGate(n).install()
            self.executor.add_node(n)
        self.profiler = _profiler(self.nodes[0])

    def loop(self) -> None:
        """Spin until every node is done, a signal, or the context ends (the last two are
        looked at every CHECK_S: in a composed rig a spin serves one message, and these
        checks cost as much as the spin's own work)."""
        next_check = 0.0
        while self.live and self.signal is None:
            now = time.monotonic()
            if now >= next_check:
                next_check = now + CHECK_S
                if not rclpy.ok():
                    break
                self._drop_done()
                if not self.live:
                    break
            if self.hot is not None:
                self.hot.spin_once(self.executor, timeout_s=0.1)
            else:
                self.executor.spin_once(timeout_sec=0.1)

    def _drop_done(self) -> None:
        """The nodes that say they are done leave the loop (and, with others still live, the
        executor and the sample path)."""
        for n in [n for n in self.live if getattr(n, 'done', False)]:
            self.live.remove(n)
            self.codes[self.names[id(n)]] = int(getattr(n, 'exit_code', 0))
            if len(self.nodes) > 1:          # the others go on without it
                if self.hot is not None:
                    self.hot.drop(n)
                self.executor.remove_node(n)
                _stop_node(n)

    def finish(self) -> None:
        """The profile written, every node stopped in reverse order, rclpy shut down."""
        if self.profiler is not None:
            self.profiler.disable()
            name = self.names[id(self.nodes[0])] if len(self.nodes) == 1 else 'rig'
            os.makedirs(os.environ['XYTABLE_PROFILE_DIR'], exist_ok=True)
            self.profiler.dump_stats(os.path.join(os.environ['XYTABLE_PROFILE_DIR'],
                                                  f'{name}.prof'))
        for n in reversed(self.nodes):
            if n in self.live or len(self.nodes) == 1:
                self.codes.setdefault(self.names.get(id(n), '?'), int(getattr(n, 'exit_code', 0)))
                _stop_node(n, teardown=True)
        if rclpy.ok():
            rclpy.shutdown()

    def exit_code(self) -> int:
        """The first non-zero exit code in stopping order, else 0."""
        for n in reversed(self.nodes):
            if self.codes.get(self.names.get(id(n)), 0):
                return self.codes[self.names[id(n)]]
        return self.codes.get('config', 0)


# A node's last messages are delivered before it is destroyed, for at most this long [s]:
# longer than the writer's heartbeat period (50 ms with the packaged transport profile, 3 s
# under Fast DDS's own default, which a user's profile may keep), because a message a reader
# lost at the transport is sent again only after the writer's next heartbeat; a writer
# destroyed sooner takes it away from the reader (the recorder) for good.
DELIVERY_WAIT_S = 4.0

# The process's teardown (destroy the nodes, shut rclpy down, exit) comes after every node's
# work is done and delivered. A process still alive this long after the teardown began gets
# every thread's stack in its log. The stacks come from faulthandler's own thread, which
# needs neither the GIL nor the main thread. A hang here is in native code (rclpy, the DDS)
# that Python cannot interrupt; only its stack says where. [s]
TEARDOWN_REPORT_S = 10.0


def _stop_node(node: Node, teardown: bool = False) -> None:
    """safe_stop(), then the node's publishers delivered (bounded), then destroyed.
    ``teardown``: the process ends after this; from here on a hang reports its stacks."""
    stop = getattr(node, 'safe_stop', None)
    if stop is not None:
        try:
            stop()
        except Exception as exc:  # noqa: BLE001 - report, keep shutting down
            print(f'[ERROR] {node.get_name()}: safe_stop failed: {exc}', file=sys.stderr,
                  flush=True)
    undelivered = deliver(node, DELIVERY_WAIT_S)
    if undelivered:
        print(f'[WARN] {node.get_name()}: {", ".join(undelivered)} not acknowledged by every '
              f'reliable subscriber within {DELIVERY_WAIT_S:g} s; destroyed anyway',
              file=sys.stderr, flush=True)
    if teardown:
        try:
            faulthandler.dump_traceback_later(TEARDOWN_REPORT_S, repeat=False, file=sys.stderr)
        except (OSError, ValueError, AttributeError):   # a stderr without a file descriptor
            pass
    node.destroy_node()


def deliver(node: Node, timeout_s: float) -> list[str]:
    """Wait until every reliable subscriber has acknowledged what the node's publishers sent
    (at most ``timeout_s`` in all); the topics that were not, if any.

    Fast DDS publishes asynchronously: a DataWriter destroyed right after its last write drops
    what its readers have not acknowledged yet. A composed rig destroys a node that is done
    while the others (the recorder) go on in the same process, and the hardware's last
    FINISHED sample went with it.
    """
    from rclpy.duration import Duration
    deadline = time.monotonic() + timeout_s
    late = []
    for pub in list(node.publishers):
        left = max(0.0, deadline - time.monotonic())
        try:
            if not pub.wait_for_all_acked(Duration(seconds=left)):
                late.append(pub.topic_name)
        except Exception:  # noqa: BLE001 - a context already shut down: nothing to deliver
            return late
    return late
