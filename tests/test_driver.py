"""The emulator swapped for the driver node + an emulated board over a pty or UDP."""
import json
import subprocess
import time

import numpy as np
import pytest
from helpers.cli import xytable


def _load(bag):
    from xytable_analysis.bag_io import load_run
    return load_run(bag)


def _encoder_statuses(bag):
    from pathlib import Path
    from rosbags.highlevel import AnyReader
    with AnyReader([Path(bag)]) as reader:
        conns = [c for c in reader.connections if c.topic == '/table/encoder']
        return {reader.deserialize(raw, c.msgtype).status for c, _, raw in reader.messages(connections=conns)}


def test_driver_run_matches_the_emulator_bit_for_bit(reference_runs, ros_env, tmp_path):
    bag = str(tmp_path / 'driver')
    xytable(['run', '--hardware', 'driver', '--cycles', '2', '--seed', '5', '--bag', bag],
            ros_env, check=True)
    emu, drv = _load(reference_runs['adaptive']), _load(bag)
    np.testing.assert_array_equal(emu.encoder_counts, drv.encoder_counts)
    np.testing.assert_array_equal(emu.parameters, drv.parameters)
    assert drv.topics.get('/table/truth', 0) == 0    # a real rig has no truth
    assert drv.info['hardware'] == 'driver'


def test_driver_over_udp_is_the_pty_path_bit_for_bit(reference_runs, ros_env, tmp_path):
    from xytable_bringup.graph.nodes import executable
    board = subprocess.Popen([executable('xytable_hw_sim', 'emulated_board'), '--transport', 'udp',
                              '--port', '0', '--seed', '5'], env=ros_env, stdout=subprocess.PIPE,
                             text=True)
    try:
        port = board.stdout.readline().strip()
        assert port.startswith('udp:127.0.0.1:')
        bag = str(tmp_path / 'udp')
        xytable(['run', '--hardware', 'driver', '--port', port, '--cycles', '2', '--seed', '5',
                 '--bag', bag], ros_env, check=True)
        # lockstep over UDP is the pty path's run (which is the emulator's), bit for bit
        emu, udp = _load(reference_runs['adaptive']), _load(bag)
        np.testing.assert_array_equal(emu.encoder_sample, udp.encoder_sample)
        np.testing.assert_array_equal(emu.encoder_counts, udp.encoder_counts)
        np.testing.assert_array_equal(emu.parameters, udp.parameters)
        np.testing.assert_array_equal(emu.da_command, udp.da_command)
        assert udp.info['hardware'] == 'driver'
    finally:
        board.terminate()
        board.wait(10)


def test_crc_errors_and_dropped_frames_are_counted_and_survived(reference_runs, ros_env, tmp_path):
    """Lockstep over a noisy wire: the board repeats samples, the controller answers repeats,
    so the run is the clean one; the damage is counted."""
    bag = str(tmp_path / 'noisy')
    xytable(['run', '--hardware', 'driver', '--cycles', '2', '--seed', '5', '--bag', bag,
             '--board-args', '--crc-error-rate 0.02 --drop-rate 0.02 --fault-seed 4'],
            ros_env, check=True)
    run, clean = _load(bag), _load(reference_runs['adaptive'])
    hw = run.diagnostics['xytable_hw_sim: amplifiers']
    assert int(hw['crc_errors_host']) > 10 and int(hw['lost_frames_host']) > 10
    np.testing.assert_array_equal(run.encoder_counts, clean.encoder_counts)
    # (The damage is on the board's frames only; how often the controller then sees a board
    # repeat of a sample it already answered depends on timing, not on the injected faults,
    # so it is not asserted: a loaded machine gave 10 where an idle one gives more.)


@pytest.mark.parametrize('fault,needle', [('--mute-at-sample 300', 'board silent'),
                                          ('--reset-at-sample 300', 'board reset')])
def test_pulled_cable_and_board_reset_go_to_a_safe_state(ros_env, tmp_path, fault, needle):
    bag = str(tmp_path / 'fault')
    t0 = time.monotonic()
    proc = xytable(['run', '--hardware', 'driver', '--cycles', '2', '--bag', bag,
                    '--board-args', fault, '--stall-timeout', '3'], ros_env, timeout=120)
    assert time.monotonic() - t0 < 60
    assert proc.returncode == 3, proc.stdout + proc.stderr
    assert needle in proc.stderr and 'stopped the run' in proc.stderr
    run = _load(bag)
    hw = run.diagnostics['xytable_hw_sim: amplifiers']
    assert needle in hw['fault_reason']
    assert 1 in _encoder_statuses(bag)                    # a FAULT sample went out
    ctl = run.diagnostics['xytable_controller']
    assert int(ctl['hardware_fault']) >= 1 or ctl['_message'].startswith('hardware silent')
    # after the fault the controller commanded nothing but zero, and the driver forwarded
    # nothing more to the board (one setpoint per sample up to the fault at sample 300)
    after = run.state_sample >= 300
    assert np.all(run.da_command[after & (run.status != 0)] == 0)
    assert int(hw['setpoints_sent']) <= 305, hw['setpoints_sent']
