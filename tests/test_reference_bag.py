"""The committed reference run (bags/) as a regression fixture."""
import json
import os
import shlex
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml
from helpers.cli import ROOT, xytable

REF = os.path.join(ROOT, 'bags', 'reference_full_unknown_adaptive_100hz')


def readme_command() -> list[str]:
    """The arguments of the ./xytable command that bags/README.md gives for the reference."""
    text = open(os.path.join(ROOT, 'bags', 'README.md'), encoding='utf-8').read()
    block = text[text.index('```') + 3:text.index('```', text.index('```') + 3)]
    words = shlex.split(block.replace('\\\n', ' '))
    assert words[0] == './xytable', words
    return words[1:]


def test_reference_analysis_is_unchanged(ros_env):
    js = json.loads(xytable(['analyze', REF, '--json'], ros_env, check=True).stdout)
    assert js['scenario'] == 'full-unknown-adaptive' and js['seed'] == 7
    assert js['sample_rate_hz'] == pytest.approx(100.0)
    c = {r['cycle']: r for r in js['cycles']}
    assert c[1]['y_max_mm'] == pytest.approx(4.789280934521689, rel=1e-9)
    assert c[2]['y_max_mm'] == pytest.approx(1.3341063542622322, rel=1e-9)
    assert c[2]['x_rms_mm'] == pytest.approx(0.16667423366105877, rel=1e-9)
    assert c[1]['y_max_mm'] / c[2]['y_max_mm'] > 3.0      # adaptation at work


def test_rerun_reproduces_the_reference_encoder_stream(ros_env, tmp_path):
    """Lockstep is deterministic: the same command gives the committed encoder stream."""
    from xytable_analysis.bag_io import load_run
    bag = str(tmp_path / 'again')
    args = readme_command()
    args[args.index('--bag') + 1] = bag            # the command as bags/README.md gives it
    xytable(args, ros_env, check=True)
    ref, new = load_run(REF), load_run(bag)
    # Every sample of the committed bag is in the rerun's (the hardware now ends a run only
    # once the recorder has written its last sample), and the streams are identical.
    common, ir, inew = np.intersect1d(ref.encoder_sample, new.encoder_sample, return_indices=True)
    assert len(common) == len(ref.encoder_sample) == len(new.encoder_sample)
    np.testing.assert_array_equal(ref.encoder_counts[ir], new.encoder_counts[inew])
    common, ir, inew = np.intersect1d(ref.state_sample, new.state_sample, return_indices=True)
    assert len(common) == len(ref.state_sample) == len(new.state_sample)
    np.testing.assert_array_equal(ref.parameters[ir], new.parameters[inew])


def test_replay_publishes_the_bag_with_clock(ros_env):
    import rclpy
    from rosgraph_msgs.msg import Clock
    from xytable_msgs.msg import EncoderSample
    from xytable_common.qos import CLOCK_QOS, STREAM_QOS
    from xytable_contract.topics import ENCODER_TOPIC
    proc = subprocess.Popen([sys.executable, '-m', 'xytable_bringup.cli', 'replay', REF,
                             '--rate', '20', '--topics', '/table/encoder', '/clock',
                             '--wait-for-subscribers', '1'],
                            cwd=ROOT, env=ros_env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    rclpy.init(domain_id=int(ros_env['ROS_DOMAIN_ID']))
    try:
        node = rclpy.create_node('replay_probe')
        got, clocks = [], []
        node.create_subscription(EncoderSample, ENCODER_TOPIC,
                                 lambda m: got.append(m.sample), STREAM_QOS)
        node.create_subscription(Clock, '/clock', lambda m: clocks.append(m.clock.sec * 1e9 + m.clock.nanosec),
                                 CLOCK_QOS)
        end = time.monotonic() + 60
        while proc.poll() is None and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        # The replay exits once every message is acknowledged, i.e. in this process's DDS
        # queues; a slow probe takes them later (spin_once serves one message a call).
        quiet_since = time.monotonic()
        seen = -1
        while time.monotonic() - quiet_since < 1.0 and time.monotonic() < end + 30:
            rclpy.spin_once(node, timeout_sec=0.05)
            if len(got) + len(clocks) != seen:
                seen, quiet_since = len(got) + len(clocks), time.monotonic()
        node.destroy_node()
    finally:
        rclpy.shutdown()
    out = proc.communicate(timeout=30)[0]
    assert proc.returncode == 0, out
    with open(os.path.join(REF, 'metadata.yaml')) as fh:
        meta = yaml.safe_load(fh)['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in meta['topics_with_message_count']}
    n_enc, n_clock = counts['/table/encoder'], counts['/clock']
    assert len(got) == n_enc and got == sorted(got), (len(got), n_enc)   # every message
    assert len(clocks) == n_clock and np.all(np.diff(clocks) >= 0), (len(clocks), n_clock)
