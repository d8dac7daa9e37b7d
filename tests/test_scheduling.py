"""Real-time scheduling of the sample loop's processes: the CPU wake-up latency request
(PM QoS, /dev/cpu_dma_latency) and what ./xytable run hands each process."""
from __future__ import annotations

import os
import shutil
import struct

import pytest

from xytable_bringup.graph.processes import Launch
from xytable_bringup.graph.run import prepare, RunError, RunSpec
from xytable_common import scheduling


@pytest.fixture(autouse=True)
def _release():
    yield
    scheduling.release_cpu_latency()


def test_the_request_is_written_and_held_open_until_replaced(tmp_path):
    dev = tmp_path / 'cpu_dma_latency'
    dev.write_bytes(b'')
    assert '<= 0 us' in scheduling.request_cpu_latency(0, str(dev))
    assert struct.unpack('i', dev.read_bytes()) == (0,)
    first = scheduling.held_cpu_latency()
    os.fstat(first)                                  # still open: the request holds
    assert scheduling.request_cpu_latency(5, str(dev))
    assert scheduling.held_cpu_latency() != first    # one request per process
    with pytest.raises(OSError):
        os.fstat(first)


def test_a_refused_request_warns_and_the_process_runs_on(tmp_path, capsys):
    assert scheduling.request_cpu_latency(0, str(tmp_path / 'absent')) == ''
    err = capsys.readouterr().err
    assert 'not opened' in err and 'absent' in err
    assert scheduling.held_cpu_latency() is None
    with pytest.raises(ValueError, match='>= 0'):
        scheduling.request_cpu_latency(-1, str(tmp_path / 'absent'))


def test_the_environment_selects_it(tmp_path, monkeypatch, capsys):
    dev = tmp_path / 'cpu_dma_latency'
    dev.write_bytes(b'')
    monkeypatch.setattr(scheduling, 'CPU_DMA_LATENCY_DEVICE', str(dev))
    for var in ('XYTABLE_CPU', 'XYTABLE_RT_PRIORITY'):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setenv('XYTABLE_CPU_LATENCY_US', '0')
    assert 'CPU wake-up latency <= 0 us' in scheduling.apply_realtime_scheduling()
    assert struct.unpack('i', dev.read_bytes()) == (0,)
    monkeypatch.setenv('XYTABLE_CPU_LATENCY_US', 'fast')
    assert scheduling.apply_realtime_scheduling() == ''
    assert 'XYTABLE_CPU_LATENCY_US=fast' in capsys.readouterr().err


@pytest.mark.skipif(not os.access(scheduling.CPU_DMA_LATENCY_DEVICE, os.W_OK),
                    reason='no write access to /dev/cpu_dma_latency here')
def test_the_kernel_holds_the_bound_while_the_request_is_open():
    def current() -> int:
        with open(scheduling.CPU_DMA_LATENCY_DEVICE, 'rb') as fh:
            return struct.unpack('i', fh.read(4))[0]
    assert scheduling.request_cpu_latency(7)
    assert current() <= 7
    scheduling.release_cpu_latency()


def _env(tmp_path, **kw):
    launch = Launch(prepare(RunSpec(scenario='pd', cycles=1, bag=str(tmp_path / 'bag'), **kw)))
    shutil.rmtree(launch.work)
    return {label: launch.node_env(label)
            for label in ('hardware', 'controller', 'recorder', 'trajectory')}


def test_realtime_runs_hand_the_request_to_the_sample_loop_only(tmp_path):
    env = _env(tmp_path, clock_mode='realtime')
    for label in ('hardware', 'controller'):
        assert env[label]['XYTABLE_CPU_LATENCY_US'] == '0'
        assert env[label]['XYTABLE_RT_PRIORITY'] == '50'
    for label in ('recorder', 'trajectory'):
        assert 'XYTABLE_CPU_LATENCY_US' not in env[label]
        assert 'XYTABLE_RT_PRIORITY' not in env[label]
    off = _env(tmp_path, clock_mode='realtime', cpu_latency_us=-1, rt_priority=0)
    assert 'XYTABLE_CPU_LATENCY_US' not in off['hardware']
    assert 'XYTABLE_RT_PRIORITY' not in off['hardware']
    lockstep = _env(tmp_path)
    assert 'XYTABLE_CPU_LATENCY_US' not in lockstep['controller']


def test_an_out_of_range_latency_is_refused(tmp_path):
    with pytest.raises(RunError, match='--cpu-latency-us -2'):
        prepare(RunSpec(scenario='pd', cycles=1, clock_mode='realtime', cpu_latency_us=-2,
                        bag=str(tmp_path / 'bag')))
