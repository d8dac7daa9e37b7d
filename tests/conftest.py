"""Fixtures for the workspace-level tests: an isolated ROS environment per test and helpers to
run the project command."""
from __future__ import annotations

import itertools
import os
import subprocess
import sys

import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from helpers.cli import xytable  # noqa: E402

# The domains of one suite: a block of 100 (0-99 by default; XYTABLE_TEST_DOMAIN_BASE=150 puts
# a second suite on the same host in 100-199, where it meets none of the first's), starting at
# the base and wrapping within the block; the shared runs take the one before the base.
_BASE = int(os.environ.get('XYTABLE_TEST_DOMAIN_BASE', '60'))
_BLOCK = 100 * (_BASE // 100)
_DOMAINS = itertools.count(_BASE)


@pytest.fixture
def ros_env():
    """Environment for processes of one test: LOCALHOST discovery and a domain of its own.

    Fast DDS shared memory left by killed processes is cleaned afterwards.
    """
    domain = _BLOCK + next(_DOMAINS) % 100
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1', RCUTILS_COLORIZED_OUTPUT='0')
    yield env
    subprocess.run(['fastdds', 'shm', 'clean'], env=env, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL, timeout=30, check=False)


@pytest.fixture(scope='session')
def reference_runs(tmp_path_factory):
    """Two-cycle lockstep runs shared by several tests: PD, adaptive full from 0 %, and a repeat
    of the latter with the same seed on the controller's and the emulator's other engine
    (python; the default is compiled)."""
    base = tmp_path_factory.mktemp('runs')
    env = dict(os.environ, ROS_DOMAIN_ID=str(_BLOCK + (_BASE - 1) % 100),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    runs = {}
    for name, scenario, extra in (('pd', 'pd', []), ('adaptive', 'full-unknown-adaptive', []),
                                  ('adaptive_again', 'full-unknown-adaptive',
                                   ['--set', 'controller.engine=python',
                                    '--set', 'xytable_hw_sim.engine=python']),
                                  ('adaptive_composed', 'full-unknown-adaptive', ['--compose'])):
        bag = str(base / name)
        proc = xytable(['run', '--scenario', scenario, '--cycles', '2', '--seed', '5', '--bag', bag,
                        *extra], env, check=True)
        runs[name] = bag
        runs[name + '_stdout'] = proc.stdout
    return runs
