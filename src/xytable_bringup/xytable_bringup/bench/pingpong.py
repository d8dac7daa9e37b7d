"""Raw rclpy ping-pong with the rig's own message types: the lockstep ceilings.

Two processes (the ceiling of the process graph; same executor as the nodes, see
xytable_common.node_utils.make_executor): ``python -m xytable_bringup.bench.pingpong pong``
answers every EncoderSample on ``bench/ping`` with an AmplifierSetpoint on ``bench/pong``;
``... ping N`` sends N pings in lockstep (the next one from the reply callback, as the
emulator does) after a handshake and prints one JSON line.

One process (the ceiling of the composed rig): ``... inprocess N WAY`` runs both nodes in this
process, served the way WAY says: ``hotpath`` (one HotPath for both, as the rig container
serves its nodes) or ``events`` (rclpy's EventsExecutor, always with a timeout: it hangs on
a wait without one). Prints one JSON line.

The acknowledgement probe: ``... acked N`` (beside ``pong``) publishes N bursts and times how
long the writer then waits for its reader's acknowledgements.

Every mode runs on the nodes' transport profile (xytable_common.transport) unless the
environment names a profile file of its own.
"""
from __future__ import annotations

import json
import sys
import time

import rclpy
from xytable_common.qos import STREAM_QOS
from xytable_common.node_utils import make_executor
from xytable_msgs.msg import AmplifierSetpoint, EncoderSample


def pong(seconds: float) -> None:
    """Answer pings for at most ``seconds``."""
    rclpy.init()
    node = rclpy.create_node('bench_pong')
    pub = node.create_publisher(AmplifierSetpoint, 'bench/pong', STREAM_QOS)

    def on_ping(msg: EncoderSample) -> None:
        pub.publish(AmplifierSetpoint(sample=msg.sample + 1, x_da=msg.x_counts, y_da=msg.y_counts))
    node.create_subscription(EncoderSample, 'bench/ping', on_ping, STREAM_QOS)
    ex = make_executor()
    ex.add_node(node)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.1)
    rclpy.shutdown()


def ping(n: int, warmup: int = 200) -> dict:
    """Lockstep round trips; returns rate and latency percentiles."""
    rclpy.init()
    node = rclpy.create_node('bench_ping')
    pub = node.create_publisher(EncoderSample, 'bench/ping', STREAM_QOS)
    rtts: list[float] = []
    state = {'k': 0, 't': 0.0, 'done': False, 'started': None}

    def send(k: int) -> None:
        state['k'], state['t'] = k, time.perf_counter()
        pub.publish(EncoderSample(sample=k, x_counts=k, y_counts=-k))

    def on_pong(msg: AmplifierSetpoint) -> None:
        if msg.sample != state['k'] + 1:
            return
        rtts.append(time.perf_counter() - state['t'])
        if len(rtts) == warmup:
            state['started'] = time.perf_counter()
        if len(rtts) >= n + warmup:
            state['done'] = True
            state['end'] = time.perf_counter()
            return
        send(state['k'] + 1)
    node.create_subscription(AmplifierSetpoint, 'bench/pong', on_pong, STREAM_QOS)
    ex = make_executor()
    ex.add_node(node)
    deadline = time.monotonic() + 30
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.05)
    while not rtts and time.monotonic() < deadline:   # handshake: resend until answered
        send(0)
        ex.spin_once(timeout_sec=0.2)
    while not state['done'] and time.monotonic() < deadline + 120:
        ex.spin_once(timeout_sec=0.5)
    rclpy.shutdown()
    import numpy as np
    r = np.asarray(rtts[warmup:]) * 1e6
    return {'round_trips': int(len(r)), 'steps_per_s': len(r) / (state['end'] - state['started']),
            'rtt_p50_us': float(np.percentile(r, 50)), 'rtt_p99_us': float(np.percentile(r, 99))}


INPROCESS_WAYS = ('hotpath', 'events')


def _serve(way: str, ping_node, pong_node, on_ping, on_pong):
    """The two nodes' subscriptions, served the way ``way`` says; returns spin(timeout_s)."""
    from xytable_common.hot_path import HotPath
    ex = make_executor('events' if way == 'events' else None)
    ex.add_node(pong_node)
    ex.add_node(ping_node)
    if way == 'events':
        pong_node.create_subscription(EncoderSample, 'bench/ping', on_ping, STREAM_QOS)
        ping_node.create_subscription(AmplifierSetpoint, 'bench/pong', on_pong,
                                      STREAM_QOS)
        return lambda timeout_s: ex.spin_once(timeout_sec=timeout_s)
    paths = HotPath(ping_node), HotPath(pong_node)
    paths[1].subscribe(EncoderSample, 'bench/ping', on_ping, STREAM_QOS, one=True)
    paths[0].subscribe(AmplifierSetpoint, 'bench/pong', on_pong, STREAM_QOS, one=True)
    paths[0].absorb(paths[1])
    return lambda timeout_s: paths[0].spin_once(ex, timeout_s)


def ping_inprocess(n: int, way: str, warmup: int = 200) -> dict:
    """Lockstep round trips between two nodes of this process; rate and latency."""
    import numpy as np
    rclpy.init()
    pong_node, ping_node = rclpy.create_node('bench_pong'), rclpy.create_node('bench_ping')
    pong_pub = pong_node.create_publisher(AmplifierSetpoint, 'bench/pong', STREAM_QOS)
    ping_pub = ping_node.create_publisher(EncoderSample, 'bench/ping', STREAM_QOS)
    rtts: list[float] = []
    state = {'k': 0, 't': 0.0, 'done': False, 'started': 0.0, 'end': 0.0}

    def send(k: int) -> None:
        state['k'], state['t'] = k, time.perf_counter()
        ping_pub.publish(EncoderSample(sample=k, x_counts=k, y_counts=-k))

    def on_ping(msg, _info=None) -> None:
        pong_pub.publish(AmplifierSetpoint(sample=msg.sample + 1, x_da=msg.x_counts,
                                           y_da=msg.y_counts))

    def on_pong(msg, _info=None) -> None:
        if msg.sample != state['k'] + 1 or state['done']:
            return
        rtts.append(time.perf_counter() - state['t'])
        if len(rtts) == warmup:
            state['started'] = time.perf_counter()
        if len(rtts) >= n + warmup:
            state['done'], state['end'] = True, time.perf_counter()
            return
        send(state['k'] + 1)
    spin = _serve(way, ping_node, pong_node, on_ping, on_pong)
    deadline = time.monotonic() + 30
    while ping_pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        spin(0.05)
    while not rtts and time.monotonic() < deadline:   # handshake: resend until answered
        send(0)
        spin(0.2)
    while not state['done'] and time.monotonic() < deadline + 120:
        spin(0.5)
    rclpy.shutdown()
    r = np.asarray(rtts[warmup:]) * 1e6
    return {'way': way, 'round_trips': int(len(r)),
            'steps_per_s': len(r) / max(state['end'] - state['started'], 1e-9),
            'rtt_p50_us': float(np.percentile(r, 50)), 'rtt_p99_us': float(np.percentile(r, 99))}


def acked(trials: int, burst: int = 200) -> dict:
    """How long a reliable writer waits for its reader's acknowledgements (what a node's
    teardown waits for, xytable_common.runner.deliver): ``trials`` bursts of ``burst`` samples
    on ``bench/ping`` to the ``pong`` process, each followed by ``wait_for_all_acked``."""
    import numpy as np
    from rclpy.duration import Duration
    rclpy.init()
    node = rclpy.create_node('bench_acked')
    pub = node.create_publisher(EncoderSample, 'bench/ping', STREAM_QOS)
    deadline = time.monotonic() + 30
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(0.5)                     # the reader's side of the match, too
    waits = []
    for _ in range(trials):
        for k in range(burst):
            pub.publish(EncoderSample(sample=k, x_counts=k, y_counts=-k))
            time.sleep(0.001)
        t = time.perf_counter()
        pub.wait_for_all_acked(Duration(seconds=10))
        waits.append(time.perf_counter() - t)
    rclpy.shutdown()
    return {'trials': trials, 'ack_wait_p50_s': float(np.percentile(waits, 50)),
            'ack_wait_max_s': float(max(waits))}


if __name__ == '__main__':
    from xytable_common.transport import use_transport_profile
    use_transport_profile()             # the nodes' own transport (unless the env names one)
    if sys.argv[1] == 'acked':
        print(json.dumps(acked(int(sys.argv[2]))))
    elif sys.argv[1] == 'inprocess':
        print(json.dumps(ping_inprocess(int(sys.argv[2]), sys.argv[3])))
    elif sys.argv[1] == 'pong':
        pong(float(sys.argv[2]) if len(sys.argv) > 2 else 60.0)
    else:
        print(json.dumps(ping(int(sys.argv[2]) if len(sys.argv) > 2 else 5000)))
