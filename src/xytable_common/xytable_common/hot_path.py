"""The sample path of a node, served without rclpy's executors (see :class:`HotPath`)."""
from __future__ import annotations

import time
from typing import Any, Callable

from rclpy.callback_groups import CallbackGroup
from rclpy.executors import ShutdownException, TimeoutException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node


DRAIN, ONE, BATCH = 0, 1, 2      # how a wake-up takes a subscription's messages (subscribe)
# The executor's turn [s] of the nodes whose executor serves only parameters, services and slow
# timers (the controller, the recorder, the trajectory): each turn rebuilds the executor's wait
# set from every entity of the node. Composed, the first node's HotPath serves all, at its turn.
HOUSEKEEPING_S = 0.05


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
    it waits on them directly (the way rclpy's own ``wait_for_message`` does), takes the
    queued messages with their MessageInfo and calls ``handler(msg, info)``; an optional
    deadline (the next sample instant of a real-time clock) wakes it on time. Everything else
    of the node (parameters, services, diagnostics and watchdog timers) is served by the
    executor every ``housekeeping_s``, and never when a deadline is closer than its margin.

    The HotPaths of several nodes in one process (the composed rig) are absorbed into one,
    which then serves all of them in one thread.
    """

    STARVATION = 10      # housekeeping periods a deadline may keep the housekeeping away

    def __init__(self, node: Node, housekeeping_s: float = 0.01, margin_s: float = 0.0004,
                 max_callbacks: int = 16) -> None:
        self._node = node
        self._context = node.context
        self._group = _Unserved()
        # (node, handle, msg_type, raw, handler, how (DRAIN | ONE | BATCH), the handle's
        # pointer: what the wait set says is ready)
        self._entries: list = []
        self._deadlines: list = []      # (node, deadline(), on_deadline(), margin [s])
        self._ticks: list = []          # [node, period [s], fn(), next time.monotonic()]
        self._next_tick = float('inf')
        self._wait_set = None
        self._housekeeping_s = housekeeping_s
        self._margin_s = margin_s
        self._max_callbacks = max_callbacks
        self._next_housekeeping = 0.0
        self._owner: HotPath | None = None     # the HotPath that absorbed this one

    def _serving(self) -> 'HotPath':
        """The HotPath that serves this one's subscriptions (itself, or its absorber)."""
        path = self
        while path._owner is not None:
            path = path._owner
        return path

    def subscribe(self, msg_type, topic: str, handler: Callable[..., None], qos,
                  raw: bool = False, batch: bool = False, one: bool = False):
        """A subscription of the sample path: ``handler(msg, message_info)`` per message, or
        with ``batch`` ``handler([(msg, message_info), ...])`` once per wake-up with every
        message taken in it, oldest first (a burst after a host stall is seen whole).

        Without ``one`` a wake-up takes every message queued, so that what arrived before a
        deadline is seen before its callback runs; with ``one`` only the oldest (a stream
        that brings one message a sample, where nothing is timed by arrival: lockstep's). The
        wait set is level-triggered, a subscription with messages left is ready again at
        once, and ``one`` spares the take that finds the queue drained: ~3 us here, two on a
        lockstep sample's path."""
        sub = self._node.create_subscription(msg_type, topic, _never_called, qos,
                                             callback_group=self._group, raw=raw)
        serving = self._serving()     # also after absorb(): a node may subscribe later
        how = BATCH if batch else (ONE if one else DRAIN)
        serving._entries.append((self._node, sub.handle, sub.msg_type, raw, handler, how,
                                 sub.handle.pointer))
        serving._wait_set = None
        return sub

    def set_deadline(self, deadline: Callable[[], float | None],
                     on_deadline: Callable[[], None] | None) -> None:
        """``deadline()``: the next time.monotonic() instant to act at (None: none);
        ``on_deadline()`` is called once it has passed. With ``on_deadline`` None the
        deadline only keeps the housekeeping away from it (a node that reacts to a stream:
        when its next message is due) and never wakes the loop."""
        serving = self._serving()
        serving._deadlines = [d for d in serving._deadlines if d[0] is not self._node]
        serving._deadlines.append((self._node, deadline, on_deadline, self._margin_s))

    def every(self, period_s: float, fn: Callable[[], None]) -> None:
        """Call ``fn()`` every ``period_s`` from the sample path's loop, not the executor's
        (a timer there costs a rebuild of the executor's wait set each time it fires: the
        node's watchdog checks, at 100 Hz, would be most of its housekeeping)."""
        serving = self._serving()
        serving._ticks.append([self._node, float(period_s), fn, time.monotonic() + period_s])
        serving._ticks_changed()

    def _ticks_changed(self) -> None:
        """The next tick's time, after the ticks or their times changed."""
        self._next_tick = min((t[3] for t in self._ticks), default=float('inf'))

    def _run_ticks(self, now: float) -> None:
        for tick in self._ticks:
            if now >= tick[3]:
                tick[3] = max(tick[3] + tick[1], now)    # no catching up after a stall
                tick[2]()
        self._ticks_changed()

    def absorb(self, other: 'HotPath') -> None:
        """Serve ``other``'s subscriptions, deadline and ticks too (nodes of one process)."""
        self._entries += other._entries
        self._deadlines += other._deadlines
        self._ticks += other._ticks
        self._ticks_changed()
        other._owner = self
        self._wait_set = None

    def drop(self, node: Node) -> None:
        """Stop serving a node (it is done and about to be destroyed)."""
        self._entries = [e for e in self._entries if e[0] is not node]
        self._deadlines = [d for d in self._deadlines if d[0] is not node]
        self._ticks = [t for t in self._ticks if t[0] is not node]
        self._ticks_changed()
        self._wait_set = None

    def clear(self) -> None:
        """Forget this HotPath's node: its subscriptions and deadline (a managed node's
        cleanup; the node destroys the subscriptions)."""
        self._serving().drop(self._node)

    def _next_deadlines(self) -> tuple[float | None, float, float | None]:
        """The nearest deadline with its margin, and the nearest that wakes the loop (one
        with a callback), in one pass."""
        best, margin, waking = None, 0.0, None
        for _node, deadline, cb, m in self._deadlines:
            t = deadline()
            if t is None:
                continue
            if best is None or t < best:
                best, margin = t, m
            if cb is not None and (waking is None or t < waking):
                waking = t
        return best, margin, waking

    def _housekeeping(self, executor) -> None:
        for _ in range(self._max_callbacks):
            try:
                handler, _entity, _node = executor.wait_for_ready_callbacks(timeout_sec=0)
            except (TimeoutException, ShutdownException):
                return
            handler()
            if handler.exception() is not None:
                raise handler.exception()

    @staticmethod
    def _take(handle, msg_type, raw: bool, handler, how: int) -> None:
        """A ready subscription's messages to its handler: each queued one (DRAIN), the
        oldest (ONE) or all of them in one call (BATCH)."""
        taken_all = []
        with handle:
            while True:
                taken = handle.take_message(msg_type, raw)
                if taken is None:
                    break
                if how == BATCH:
                    taken_all.append(taken)
                    continue
                handler(*taken)
                if how == ONE:
                    return
        if taken_all:
            handler(taken_all)

    def spin_once(self, executor, timeout_s: float = 0.1) -> None:
        """Serve what is due: housekeeping, arrived messages, passed deadlines."""
        now = time.monotonic()
        deadline, margin, waking = self._next_deadlines()
        # housekeeping when due and clear of the next deadline, or when a deadline has kept
        # it away for STARVATION housekeeping periods (the timers and services must run)
        housekeeping_at = self._next_housekeeping
        if now >= housekeeping_at:
            starved = housekeeping_at + self.STARVATION * self._housekeeping_s
            if deadline is None or deadline - now > margin or now >= starved:
                self._next_housekeeping = now + self._housekeeping_s
                self._housekeeping(executor)
                now = time.monotonic()
                housekeeping_at = self._next_housekeeping
                _deadline, _margin, waking = self._next_deadlines()   # callbacks ran
            else:                 # held off: a message or a deadline opens the window
                housekeeping_at = starved
        wake = min(now + timeout_s, housekeeping_at, self._next_tick)
        if waking is not None:
            wake = min(wake, waking)
        if not self._entries:                 # e.g. the nodes with subscriptions are done
            time.sleep(max(0.0, wake - now))
            if self._ticks:
                self._run_ticks(time.monotonic())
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
            for _node, handle, msg_type, raw, handler, how, pointer in self._entries:
                if pointer in ready:
                    self._take(handle, msg_type, raw, handler, how)
        self._after_wait()

    def _after_wait(self) -> None:
        """The deadlines that have passed, then the ticks that are due."""
        if self._deadlines:
            now = time.monotonic()
            for _node, deadline_fn, on_deadline, _m in self._deadlines:
                if on_deadline is None:
                    continue
                t = deadline_fn()
                if t is not None and now >= t:
                    on_deadline()
        if self._ticks:
            now = time.monotonic()
            if now >= self._next_tick:
                self._run_ticks(now)
