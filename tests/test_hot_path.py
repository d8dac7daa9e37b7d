"""The sample path's housekeeping schedule (xytable_common.hot_path.HotPath): the executor
runs between samples, clear of the next deadline, and is never starved by one."""
from __future__ import annotations

import time

import pytest
import rclpy
from rclpy.executors import TimeoutException
from std_msgs.msg import UInt64

from xytable_common.hot_path import HotPath


class _CountingExecutor:
    """Stands in for the SingleThreadedExecutor: records when housekeeping asked it."""

    def __init__(self) -> None:
        self.calls: list[float] = []

    def wait_for_ready_callbacks(self, timeout_sec=None):
        self.calls.append(time.monotonic())
        raise TimeoutException()


@pytest.fixture
def node():
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=97)
    n = rclpy.create_node('hot_path_test', context=ctx)
    yield n
    n.destroy_node()
    rclpy.shutdown(context=ctx)


def _spin(path: HotPath, ex, seconds: float) -> int:
    end, spins = time.monotonic() + seconds, 0
    while time.monotonic() < end:
        path.spin_once(ex, timeout_s=0.005)
        spins += 1
    return spins


def test_housekeeping_runs_at_its_period_without_a_deadline(node):
    path, ex = HotPath(node, housekeeping_s=0.01), _CountingExecutor()
    _spin(path, ex, 0.2)
    assert 12 <= len(ex.calls) <= 22


def test_a_guard_deadline_keeps_it_clear_but_never_starves_it(node):
    """A deadline always closer than the margin (a stream whose next message is always
    due): housekeeping waits, then runs every STARVATION periods; the guard never wakes
    the loop (no busy spin)."""
    path, ex = HotPath(node, housekeeping_s=0.01, margin_s=0.002), _CountingExecutor()
    path.subscribe(UInt64, 'hot_path_test/none', lambda *_: None, 10)
    path.set_deadline(lambda: time.monotonic() + 0.001, None)
    spins = _spin(path, ex, 0.45)
    gaps = [b - a for a, b in zip(ex.calls, ex.calls[1:])]
    assert 2 <= len(ex.calls) <= 5
    assert all(g >= HotPath.STARVATION * 0.01 * 0.95 for g in gaps)
    assert spins < 200                      # woken by its timeout, not by the passed guard


def test_housekeeping_waits_for_the_window_after_a_deadline(node):
    """A real-time deadline every 10 ms with a 6 ms margin: housekeeping only in the 4 ms
    right after each instant, and the instants' callbacks all run."""
    period, start = 0.01, time.monotonic()
    instants = []
    state = {'next': start + period}

    def on_deadline():
        instants.append(time.monotonic())
        state['next'] += period
    path, ex = HotPath(node, housekeeping_s=0.005, margin_s=0.006), _CountingExecutor()
    path.subscribe(UInt64, 'hot_path_test/none', lambda *_: None, 10)
    path.set_deadline(lambda: state['next'], on_deadline)
    _spin(path, ex, 0.3)
    assert len(instants) >= 25
    phases = [((t - start) % period) for t in ex.calls]
    assert ex.calls and all(p < period - 0.006 + 0.001 for p in phases), phases


def test_a_subscription_made_after_absorb_is_served_by_the_absorber(node):
    """Composed nodes share one HotPath (absorb); a node that subscribes later (the
    controller joins the encoder stream once its reference is in, from a handler) is served
    by the absorbing HotPath, not by its own that nobody spins."""
    other = rclpy.create_node('hot_path_other', context=node.context)
    try:
        serving, late = HotPath(node), HotPath(other)
        serving.absorb(late)
        got: list[tuple[str, int]] = []

        def on_first(msg, _info):
            got.append(('first', msg.data))
            if len(got) == 1:
                late.subscribe(UInt64, 'hot_path_test/second',
                               lambda m, _i: got.append(('second', m.data)), 10)
        late.subscribe(UInt64, 'hot_path_test/first', on_first, 10)
        pub1 = node.create_publisher(UInt64, 'hot_path_test/first', 10)
        pub2 = node.create_publisher(UInt64, 'hot_path_test/second', 10)
        ex = _CountingExecutor()
        end = time.monotonic() + 5
        while not got and time.monotonic() < end:
            pub1.publish(UInt64(data=1))
            _spin(serving, ex, 0.05)
        end = time.monotonic() + 5
        while ('second', 2) not in got and time.monotonic() < end:
            pub2.publish(UInt64(data=2))
            _spin(serving, ex, 0.05)
        assert ('second', 2) in got, got
    finally:
        other.destroy_node()


def test_ticks_run_on_the_loop_at_their_period_absorbed_and_dropped(node):
    """HotPath.every: fn() at its period from the loop itself (the executor is not asked
    for it), without catching up after a stall; an absorbing HotPath serves the ticks of the
    one it absorbs; drop() ends a node's ticks. The loop wakes for a tick: with no
    subscription and a long timeout, spin_once still returns at the tick."""
    ctx = node.context
    other = rclpy.create_node('hot_path_test_other', context=ctx)
    try:
        path, ex = HotPath(node, housekeeping_s=10.0), _CountingExecutor()
        inner = HotPath(other, housekeeping_s=10.0)
        mine, theirs = [], []
        path.every(0.01, lambda: mine.append(time.monotonic()))
        inner.every(0.02, lambda: theirs.append(time.monotonic()))
        path.absorb(inner)
        path.subscribe(UInt64, 'hot_path_test/none', lambda *_: None, 10)
        end = time.monotonic() + 0.3
        while time.monotonic() < end:
            path.spin_once(ex, timeout_s=1.0)
        assert 22 <= len(mine) <= 31, len(mine)
        assert 11 <= len(theirs) <= 16, len(theirs)
        assert len(ex.calls) == 1                  # housekeeping once, at the start
        time.sleep(0.1)                            # a stall: one call, not ten
        before = len(mine)
        path.spin_once(ex, timeout_s=0.0)
        assert len(mine) == before + 1
        path.drop(other)
        before = len(theirs)
        _spin(path, ex, 0.1)
        assert len(theirs) == before
    finally:
        other.destroy_node()


def test_one_takes_the_oldest_a_wake_up_and_the_rest_follow_at_once(node):
    """subscribe(one=True): a wake-up hands over one message, and the wait set, which is
    level-triggered, wakes again at once for each one left (what `one` relies on); without
    it a wake-up hands over every message queued."""
    from rclpy.qos import QoSProfile
    qos = QoSProfile(depth=10)
    path, ex = HotPath(node, housekeeping_s=10.0), _CountingExecutor()
    got = {'one': [], 'drain': []}
    path.subscribe(UInt64, 'hot_path_test/one', lambda m, _i: got['one'].append(m.data), qos,
                   one=True)
    path.subscribe(UInt64, 'hot_path_test/drain', lambda m, _i: got['drain'].append(m.data),
                   qos)
    pubs = [node.create_publisher(UInt64, f'hot_path_test/{t}', qos) for t in ('one', 'drain')]
    deadline = time.monotonic() + 5.0
    while min(p.get_subscription_count() for p in pubs) < 1 and time.monotonic() < deadline:
        time.sleep(0.01)
    for i in range(3):
        for p in pubs:
            p.publish(UInt64(data=i))
    time.sleep(0.2)                       # delivered (in one process: at once)
    path.spin_once(ex, timeout_s=1.0)
    assert got == {'one': [0], 'drain': [0, 1, 2]}
    t0 = time.monotonic()
    path.spin_once(ex, timeout_s=1.0)
    path.spin_once(ex, timeout_s=1.0)
    assert got['one'] == [0, 1, 2] and time.monotonic() - t0 < 0.5
