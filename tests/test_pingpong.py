"""The bench's ping-pongs in one process (the composed rig's ceiling): each way answers every
ping, in order, over real rclpy."""
import json
import subprocess
import sys

import pytest


@pytest.mark.parametrize('way', ['hotpath', 'events'])
def test_inprocess_pingpong_answers_every_ping(way, ros_env):
    proc = subprocess.run([sys.executable, '-m', 'xytable_bringup.bench.pingpong', 'inprocess',
                           '300', way], env=ros_env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out['way'] == way and out['round_trips'] == 300
    # one ping at a time: the trips do not overlap, so their times add up to at most the run's
    # and their mean is at most 1 / rate; a nonnegative time's median is at most twice its mean
    # (Markov). Fails if the trips overlapped or were timed in another unit than the rate.
    assert out['steps_per_s'] > 0 and out['rtt_p50_us'] > 0
    assert out['rtt_p50_us'] <= 2 * 1e6 / out['steps_per_s'], out
