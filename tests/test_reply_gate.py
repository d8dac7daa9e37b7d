"""xytable_common.reply_gate: a service answer goes out at once when its client's reply reader
is in the server's graph, is held (never sent into rmw's wait) until it appears, and is
dropped, counted, when it never does."""
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from std_srvs.srv import Trigger
from xytable_common.reply_gate import ReplyGate, reply_reader_gid, reply_topic


@pytest.fixture
def graph(ros_env):
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(ros_env['ROS_DOMAIN_ID']))
    server = rclpy.create_node('gate_server', context=context)
    client_node = rclpy.create_node('gate_client', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(server)
    executor.add_node(client_node)
    yield server, client_node, executor
    executor.shutdown()
    server.destroy_node()
    client_node.destroy_node()
    rclpy.shutdown(context=context)


def _serve(server, calls):
    def poke(_req, res):
        calls.append(1)
        res.success, res.message = True, f'answer {len(calls)}'
        return res
    return server.create_service(Trigger, '~/poke', poke)


def _call(client_node, executor, timeout=20.0):
    client = client_node.create_client(Trigger, '/gate_server/poke')
    assert client.wait_for_service(timeout_sec=20)
    future = client.call_async(Trigger.Request())
    executor.spin_until_future_complete(future, timeout_sec=timeout)
    return future, client


def test_the_header_names_the_clients_reply_reader_and_the_answer_goes_out_at_once(graph):
    server, client_node, executor = graph
    gate = ReplyGate(server).install()        # services created after install are gated too
    seen = []
    srv = _serve(server, [])
    send = srv.send_response

    def spy(response, header):
        seen.append(reply_reader_gid(header))
        send(response, header)
    srv.send_response = spy
    future, client = _call(client_node, executor)
    assert future.done() and future.result().message == 'answer 1'
    gid = seen[0]
    assert gid is not None and len(gid) == 16
    infos = server.get_subscriptions_info_by_topic(reply_topic(srv.service_name), no_mangle=True)
    assert gid in [bytes(i.endpoint_gid[:16]) for i in infos]
    assert (gate.held, gate.dropped, gate.pending) == (0, 0, 0)


def test_an_answer_waits_for_its_reader_in_the_graph_and_then_goes_out(graph, monkeypatch):
    server, client_node, executor = graph
    gate = ReplyGate(server).install()
    _serve(server, calls := [])
    hidden = {'on': True}
    real = server.get_subscriptions_info_by_topic
    monkeypatch.setattr(server, 'get_subscriptions_info_by_topic',
                        lambda *a, **k: [] if hidden['on'] else real(*a, **k))
    client = client_node.create_client(Trigger, '/gate_server/poke')
    assert client.wait_for_service(timeout_sec=20)
    future = client.call_async(Trigger.Request())
    executor.spin_until_future_complete(future, timeout_sec=1.0)
    assert calls == [1] and not future.done()             # served, the answer held
    assert (gate.held, gate.pending) == (1, 1)
    hidden['on'] = False                                   # the reader is discovered
    executor.spin_until_future_complete(future, timeout_sec=20)
    assert future.done() and future.result().message == 'answer 1'
    assert (gate.pending, gate.dropped) == (0, 0)


def test_an_answer_whose_reader_never_appears_is_dropped_and_counted(graph, monkeypatch):
    server, client_node, executor = graph
    now = [0.0]
    gate = ReplyGate(server, hold_s=2.0, clock=lambda: now[0]).install()
    _serve(server, calls := [])
    monkeypatch.setattr(server, 'get_subscriptions_info_by_topic', lambda *a, **k: [])
    client = client_node.create_client(Trigger, '/gate_server/poke')
    assert client.wait_for_service(timeout_sec=20)
    future = client.call_async(Trigger.Request())
    executor.spin_until_future_complete(future, timeout_sec=0.5)
    assert calls == [1] and gate.pending == 1
    now[0] = 1.9
    executor.spin_once(timeout_sec=0.1)
    assert gate.pending == 1 and gate.dropped == 0         # still within the hold
    now[0] = 2.1
    executor.spin_until_future_complete(future, timeout_sec=0.5)
    assert (gate.pending, gate.dropped) == (0, 1) and not future.done()


def test_anything_but_rclpys_service_info_names_no_reader():
    class Fake:
        source_timestamp = 0

        class request_id:
            sequence_number = 1
    assert reply_reader_gid(Fake()) is None
    assert reply_reader_gid(object()) is None
