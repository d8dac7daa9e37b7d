"""The live view (./xytable run --live): a Foxglove WebSocket server of every recorded topic,
tested with a protocol client the project did not write, the npm package
@foxglove/ws-protocol 0.8 on node.js (tests/live_client: package.json and its lock, installed
here with npm ci), which decodes each message with the schema its channel advertises."""
import json
import os
import shutil
import socket
import subprocess
import sys

import pytest
from helpers.cli import ROOT
from helpers.probe import Probe

CLIENT = os.path.join(ROOT, 'tests', 'live_client')
pytestmark = pytest.mark.skipif(shutil.which('node') is None or shutil.which('npm') is None,
                                reason='node.js and npm are needed for the protocol client')


@pytest.fixture(scope='module')
def client_dir():
    """The client with its locked packages (npm ci from the npm registry, once)."""
    if not os.path.isdir(os.path.join(CLIENT, 'node_modules', '@foxglove', 'ws-protocol')):
        proc = subprocess.run(['npm', 'ci', '--no-audit', '--no-fund'], cwd=CLIENT,
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stdout + proc.stderr
    return CLIENT


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def _wait_listening(port: int, timeout=60.0) -> None:
    import time
    deadline = time.monotonic() + timeout
    while True:
        try:
            socket.create_connection(('127.0.0.1', port), timeout=1.0).close()
            return
        except OSError:
            assert time.monotonic() < deadline, f'nothing listens on port {port}'
            time.sleep(0.1)


TOPICS = ['/table/encoder', '/controller/state', '/joint_states', '/trajectory/path', '/clock']


def test_a_foxglove_client_decodes_every_topic_of_a_lockstep_run_in_sim_time(
        client_dir, ros_env, tmp_path):
    from xytable_analysis.bag_io import load_run
    port, bag = _free_port(), str(tmp_path / 'live')
    run = subprocess.Popen(
        [sys.executable, '-m', 'xytable_bringup.cli', 'run', '--scenario', 'pd', '--cycles', '1',
         '--seed', '5', '--bag', bag, '--live', str(port),
         '--set', 'xytable_hw_sim.start_paused=true'],
        cwd=ROOT, env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    probe = Probe(ros_env)
    client = None
    try:
        probe.wait_matched()          # the graph is up, held at sample 0 (start_paused)
        _wait_listening(port)
        client = subprocess.Popen(['node', 'client.mjs', f'ws://127.0.0.1:{port}', '120',
                                   *TOPICS], cwd=client_dir, stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True)
        subscribed = set()
        while subscribed != set(TOPICS):   # every channel advertised and subscribed
            line = client.stdout.readline()
            assert line, client.stderr.read()
            subscribed |= {json.loads(line).get('subscribed')} - {None}
        probe.spin_for(0.5)
        probe.trigger('resume')
    finally:
        probe.close()
    out = run.communicate(timeout=300)[0]
    assert run.returncode == 0, out
    rest, err = client.communicate(timeout=60)
    lines = [json.loads(x) for x in rest.splitlines()]
    assert not [x for x in lines if 'error' in x], (lines[:5], err)
    assert lines[-1] == {'done': 'closed'}, lines[-3:]      # the server ended with the run
    got = {}
    for x in lines[:-1]:
        got.setdefault(x['topic'], []).append(x)
    recorded = load_run(bag)
    # every encoder sample of the run from the one after the client subscribed (the run held
    # at sample 0 meanwhile; sample 0 itself may have been repeated, as the handshake does,
    # after the client came), decoded, with the bag's counts and its sim time
    def received(topic):
        return {int(m['message']['sample']): m for m in got[topic]}
    enc = received('/table/encoder')
    assert set(recorded.encoder_sample[1:]) <= set(enc) <= set(recorded.encoder_sample)
    for k, counts in zip(recorded.encoder_sample[1::50], recorded.encoder_counts[1::50]):
        m = enc[int(k)]
        assert [m['message']['x_counts'], m['message']['y_counts']] == counts.tolist()
        assert m['schemaName'] == 'xytable_msgs/msg/EncoderSample'
    period_ns = round(recorded.sample_period_s * 1e9)
    stamps = [int(m['timestamp']) for m in got['/clock']]
    assert stamps == sorted(stamps) and stamps[-1] == recorded.encoder_sample[-1] * period_ns
    states = received('/controller/state')
    assert set(recorded.state_sample[1:]) <= set(states) <= set(recorded.state_sample)
    joints = got['/joint_states']
    assert joints[0]['message']['name'] == ['x', 'y']
    assert recorded.topics['/joint_states'] - 1 <= len(joints) <= recorded.topics[
        '/joint_states']                                              # sample 0's, maybe
    # transient local: published before the client came, sent when it subscribed
    assert len(got['/trajectory/path']) == 1 and len(
        got['/trajectory/path'][0]['message']['poses']) > 100


def _panels(layout):
    """The panel ids of a layout tree (Foxglove's mosaic: ids at the leaves)."""
    if isinstance(layout, str):
        return [layout]
    return _panels(layout['first']) + _panels(layout['second'])


def test_the_foxglove_layout_plots_fields_that_the_run_records():
    """docs/foxglove/xytable_layout.json: every panel placed, every plotted path a field of a
    recorded topic's type (the live view's channels, a bag's topics), the estimates labelled
    as the analysis names them."""
    import re
    from xytable_analysis.metrics import PARAMETER_NAMES
    from xytable_bag.typestore import RIG_TOPICS, rig_typestore
    layout = json.load(open(os.path.join(ROOT, 'docs', 'foxglove', 'xytable_layout.json')))
    assert sorted(_panels(layout['layout'])) == sorted(layout['configById'])
    store = rig_typestore()

    def field_type(msgtype, fields):
        for name in fields:
            defs = dict((f[0], f[1]) for f in store.fielddefs[msgtype][1])
            assert name in defs, (msgtype, name)
            node = defs[name]
            while node[0] in (3, 4):             # array / sequence of ...
                node = node[1][0]
            msgtype = node[1] if node[0] == 2 else None
        return msgtype
    seen = []
    for panel_id, cfg in layout['configById'].items():
        paths = [p['value'] for p in cfg.get('paths', [])] + (
            [cfg['xAxisPath']['value']] if 'xAxisPath' in cfg else [])
        if 'topicPath' in cfg:
            paths.append(cfg['topicPath'])
        for path in paths:
            topic, _, rest = path.partition('.')
            assert topic in RIG_TOPICS, (panel_id, path)
            fields = [re.sub(r'\[\d+\]$', '', f) for f in rest.split('.') if f]
            field_type(RIG_TOPICS[topic], fields)
            seen.append(path)
        for p in cfg.get('paths', []):
            m = re.fullmatch(r'/controller/state\.parameters\[(\d+)\]', p['value'])
            if m:
                assert p['label'] == PARAMETER_NAMES[int(m.group(1))], p
    assert {'/controller/state.tracking_error[0]', '/table/setpoint.x_da',
            '/table/position.point.x', '/trajectory/reference_point.point.y'} <= set(seen)
