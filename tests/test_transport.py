"""The packaged Fast DDS profile: what it sets, that every node process applies it before
rclpy.init, and that a user's own profile file wins."""
import xml.etree.ElementTree as ET

from xytable_common.transport import (HEARTBEAT_PERIOD_S, NACK_SUPPRESSION_S, PROFILE_ENV,
                                      PROFILE_FILE, use_transport_profile)

NS = {'p': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}


def test_the_profile_is_the_default_writer_with_the_documented_times():
    root = ET.parse(PROFILE_FILE).getroot()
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


def test_unset_the_packaged_profile_is_used_and_a_users_own_is_kept():
    env = {}
    assert use_transport_profile(env) == str(PROFILE_FILE)
    assert all(env[name] == str(PROFILE_FILE) for name in PROFILE_ENV)
    mine = {'FASTDDS_DEFAULT_PROFILES_FILE': '/etc/my_profile.xml'}
    assert use_transport_profile(mine) is None
    assert mine == {'FASTDDS_DEFAULT_PROFILES_FILE': '/etc/my_profile.xml'}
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
