"""The packaged Fast DDS profile: what it sets, that every node process applies it before
rclpy.init, and that a user's own profile file wins."""
import xml.etree.ElementTree as ET

import pytest
from xytable_common.transport import (HEARTBEAT_PERIOD_S, LOCALHOST_PROFILE_FILE,
                                      NACK_SUPPRESSION_S, PROFILE_ENV, PROFILE_FILE, RANGE_ENV,
                                      use_transport_profile)

NS = {'p': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}


@pytest.mark.parametrize('path', [PROFILE_FILE, LOCALHOST_PROFILE_FILE], ids=['plain', 'localhost'])
def test_the_profile_is_the_default_writer_with_the_documented_times(path):
    root = ET.parse(path).getroot()
    writers = root.findall('p:data_writer', NS)
    assert len(writers) == 1 and writers[0].get('is_default_profile') == 'true'
    hb = writers[0].find('p:times/p:heartbeatPeriod', NS)
    period = int(hb.find('p:sec', NS).text) + 1e-9 * int(hb.find('p:nanosec', NS).text)
    assert period == HEARTBEAT_PERIOD_S
    ns = writers[0].find('p:times/p:nackSupressionDuration', NS)
    suppression = int(ns.find('p:sec', NS).text) + 1e-9 * int(ns.find('p:nanosec', NS).text)
    assert suppression == NACK_SUPPRESSION_S
    # nothing but the writer's times: the topics' QoS stay the code's
    assert [e.tag.split('}')[1] for e in writers[0].iter()] == [
        'data_writer', 'times', 'heartbeatPeriod', 'sec', 'nanosec', 'nackSupressionDuration',
        'sec', 'nanosec']


def test_the_localhost_profile_is_loopback_udp_only():
    root = ET.parse(LOCALHOST_PROFILE_FILE).getroot()
    (transport,) = root.findall('p:transport_descriptors/p:transport_descriptor', NS)
    assert transport.find('p:type', NS).text == 'UDPv4'
    assert [a.text for a in transport.findall('p:interfaceWhiteList/p:address', NS)] == ['127.0.0.1']
    (participant,) = root.findall('p:participant', NS)
    assert participant.get('is_default_profile') == 'true'
    rtps = participant.find('p:rtps', NS)
    assert rtps.find('p:useBuiltinTransports', NS).text == 'false'      # no shared memory
    builtin = rtps.find('p:builtin', NS)
    assert builtin.find('p:metatrafficMulticastLocatorList', NS) is None   # no multicast
    for where in ('p:metatrafficUnicastLocatorList', 'p:initialPeersList'):
        addresses = [a.text for a in builtin.findall(f'{where}/p:locator/p:udpv4/p:address', NS)]
        assert addresses == ['127.0.0.1'], where


def test_localhost_takes_the_loopback_profile_and_other_ranges_keep_rmws_transports():
    env = {RANGE_ENV: 'LOCALHOST'}
    assert use_transport_profile(env) == str(LOCALHOST_PROFILE_FILE)
    assert env[RANGE_ENV] == 'SYSTEM_DEFAULT'      # rmw_fastrtps then takes the profile's
    for keep in ({RANGE_ENV: 'SUBNET'}, {RANGE_ENV: 'LOCALHOST', 'ROS_STATIC_PEERS': '10.0.0.2'}):
        before = dict(keep)
        assert use_transport_profile(keep) == str(PROFILE_FILE)
        assert keep[RANGE_ENV] == before[RANGE_ENV]


def test_unset_the_packaged_profile_is_used_and_a_users_own_is_kept():
    env = {}
    assert use_transport_profile(env) == str(PROFILE_FILE)
    assert all(env[name] == str(PROFILE_FILE) for name in PROFILE_ENV)
    mine = {'FASTDDS_DEFAULT_PROFILES_FILE': '/etc/my_profile.xml', RANGE_ENV: 'LOCALHOST'}
    assert use_transport_profile(mine) is None
    assert mine == {'FASTDDS_DEFAULT_PROFILES_FILE': '/etc/my_profile.xml', RANGE_ENV: 'LOCALHOST'}
    empty = {'FASTRTPS_DEFAULT_PROFILES_FILE': ''}          # set but empty: not a profile
    assert use_transport_profile(empty) == str(PROFILE_FILE)


def test_every_node_process_applies_it_before_rclpy_init():
    import inspect
    from xytable_common import runner
    src = inspect.getsource(runner.run_nodes)
    assert src.index('use_transport_profile()') < src.index('rclpy.init(')


def test_the_readme_says_the_profiles_period():
    import os
    readme = os.path.join(os.path.dirname(__file__), '..', 'README.md')
    with open(readme, encoding='utf-8') as fh:
        text = fh.read()
    assert 'fastdds_profile.xml' in text
    text = text.replace('\n', ' ')
    assert f'{HEARTBEAT_PERIOD_S * 1e3:g} ms instead of Fast DDS\'s 3 s' in text
    assert f'NACK that comes within {NACK_SUPPRESSION_S * 1e3:g} ms of a sample' in text


def test_a_node_process_has_no_shared_memory_and_a_localhost_client_reaches_it(ros_env):
    """The hardware node under LOCALHOST runs no shared-memory threads of Fast DDS, and a plain
    rclpy client with rmw_fastrtps' own LOCALHOST transports (a ros2 CLI's) reaches it."""
    import os
    import subprocess
    import rclpy
    from helpers.procs import stop
    from rcl_interfaces.srv import ListParameters
    from xytable_bringup.graph.nodes import executable
    proc = subprocess.Popen([executable('xytable_hw_sim', 'sim_node')], env=ros_env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(ros_env['ROS_DOMAIN_ID']))
    node = rclpy.create_node('transport_probe', context=context)
    try:
        client = node.create_client(ListParameters, '/xytable_hw_sim/list_parameters')
        assert client.wait_for_service(timeout_sec=30), 'the node was not found over loopback UDP'
        from rclpy.executors import SingleThreadedExecutor
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        future = client.call_async(ListParameters.Request())
        executor.spin_until_future_complete(future, timeout_sec=30)
        assert future.done() and 'sample_rate_hz' in future.result().result.names
        names = [open(f'/proc/{proc.pid}/task/{t}/comm').read().strip()
                 for t in os.listdir(f'/proc/{proc.pid}/task')]
        assert any(n.startswith('dds.udp') for n in names), names
        assert not any(n.startswith('dds.shm') for n in names), names
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
        stop(proc)
