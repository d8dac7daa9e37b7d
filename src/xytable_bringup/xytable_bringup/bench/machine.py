"""The machine's own limits, measured by the bench beside the rig: the raw rclpy ping-pongs
(two processes, and two nodes in one process), a SCHED_FIFO thread's wake-up latency, and
the provenance of a result (machine, date, command, commit)."""
from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time


def pingpong(env: dict, n: int = 5000) -> dict:
    """The raw two-process rclpy ping-pong rate with the rig's message types."""
    pong = subprocess.Popen([sys.executable, '-m', 'xytable_bringup.bench.pingpong', 'pong', '120'],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        out = subprocess.run([sys.executable, '-m', 'xytable_bringup.bench.pingpong', 'ping', str(n)],
                             env=env, capture_output=True, text=True, timeout=180)
        return json.loads(out.stdout.strip().splitlines()[-1])
    finally:
        pong.kill()
        pong.wait()


def ack_waits(env: dict, trials: int) -> dict:
    """The acknowledgement probe (bench/pingpong.py ``acked``) on the nodes' transport
    profile and on Fast DDS's own defaults (a profile file that sets nothing)."""
    import tempfile
    with tempfile.TemporaryDirectory(prefix='xytable-bench-') as tmp:
        plain = os.path.join(tmp, 'fastdds_defaults.xml')
        with open(plain, 'w', encoding='utf-8') as fh:
            fh.write('<?xml version="1.0" encoding="UTF-8" ?>\n<profiles xmlns="http://www.'
                     'eprosima.com/XMLSchemas/fastRTPS_Profiles"/>\n')
        out = {}
        for key, profile in (('packaged', None), ('fastdds_default', plain)):
            got = _ack_wait(env, trials, profile)
            out[f'ack_wait_p50_s_{key}'] = got['ack_wait_p50_s']
            out[f'ack_wait_max_s_{key}'] = got['ack_wait_max_s']
        return out


def _ack_wait(env: dict, trials: int, profile: str | None) -> dict:
    """One acknowledgement probe beside a ``pong``: on the nodes' transport profile (None)
    or on the profile file given."""
    from xytable_common.transport import PROFILE_ENV
    run_env = {k: v for k, v in env.items() if k not in PROFILE_ENV}
    if profile:
        run_env.update({name: profile for name in PROFILE_ENV})
    pong = subprocess.Popen([sys.executable, '-m', 'xytable_bringup.bench.pingpong', 'pong',
                             '120'], env=run_env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        run = subprocess.run([sys.executable, '-m', 'xytable_bringup.bench.pingpong', 'acked',
                              str(trials)], env=run_env, capture_output=True, text=True,
                             timeout=180, check=True)
    finally:
        pong.kill()
        pong.wait()
    return json.loads(run.stdout.strip().splitlines()[-1])


def pingpong_inprocess(env: dict, n: int) -> dict:
    """The ping-pong of two nodes in one process, each way rclpy offers it here (bench/
    pingpong.py INPROCESS_WAYS), and the best: the ceiling of the composed rig."""
    from xytable_bringup.bench.pingpong import INPROCESS_WAYS
    out = {}
    for way in INPROCESS_WAYS:
        run = subprocess.run([sys.executable, '-m', 'xytable_bringup.bench.pingpong',
                              'inprocess', str(n), way], env=env, capture_output=True,
                             text=True, timeout=300, check=True)
        out[f'pingpong_inprocess_steps_per_s_{way}'] = json.loads(
            run.stdout.strip().splitlines()[-1])['steps_per_s']
    best = max(INPROCESS_WAYS, key=lambda w: out[f'pingpong_inprocess_steps_per_s_{w}'])
    out['pingpong_inprocess_steps_per_s'] = out[f'pingpong_inprocess_steps_per_s_{best}']
    out['pingpong_inprocess_way'] = best
    return out


def provenance(command: str) -> dict:
    """Where results come from: the machine, the date, the command and the commit (with
    '+changes' when tracked files differ from it)."""
    from xytable_bringup.graph.run import repo_root
    root = repo_root()

    def git(*args):
        try:
            return subprocess.run(['git', '-C', root, *args], capture_output=True, text=True,
                                  timeout=30).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            return ''
    commit = git('rev-parse', '--short=12', 'HEAD') or 'unknown'
    if git('status', '--porcelain', '--untracked-files=no'):
        commit += '+changes'
    return {'machine': f'{platform.node()} {platform.machine()}, {os.cpu_count()} cores, '
                       f'Python {platform.python_version()}',
            'date': time.strftime('%Y-%m-%d %H:%M'), 'command': command, 'commit': commit}


# the wake-up measurements: the OS's idling (-1) and the request the realtime runs hold (0)
WAKEUP_SETTINGS = {'default': -1, 'latency0': 0}


def wakeup_latency(env: dict, n: int, keys=tuple(WAKEUP_SETTINGS)) -> dict:
    """A SCHED_FIFO thread sleeping to 1 kHz instants: how late it runs, for each of ``keys``
    (WAKEUP_SETTINGS: without and with the CPU wake-up latency request, --cpu-latency-us)."""
    out = {}
    for key in keys:
        latency = WAKEUP_SETTINGS[key]
        run = subprocess.run([sys.executable, '-m', 'xytable_bringup.bench.wakeup', str(n), '1000',
                              str(latency), '50'], env=env, capture_output=True, text=True,
                             timeout=120, check=True)
        out[key] = json.loads(run.stdout.strip().splitlines()[-1])
    return out
