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


def test_after_a_board_reset_deactivate_activate_goes_on_with_the_sample_numbers(ros_env,
                                                                                tmp_path):
    """The board reboots at its sample 300 (a new boot id, its count from 0 again): the
    hardware faults; deactivate -> activate re-arms it and the run goes on from sample 301 (the
    driver offsets the board's numbers), the controller commanding again. Without the offset
    the controller took every sample of the new boot for one going backwards."""
    import os
    import signal
    import sys
    from helpers.cli import ROOT
    from helpers.probe import Probe
    from helpers.runs import encoder_samples_written
    bag = str(tmp_path / 'reset')
    proc = subprocess.Popen([sys.executable, '-m', 'xytable_bringup.cli', 'run', '--hardware',
                             'driver', '--cycles', '2', '--bag', bag, '--board-args',
                             '--reset-at-sample 300', '--stall-timeout', '60'], cwd=ROOT,
                            env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    probe = Probe(ros_env)
    try:
        deadline = time.monotonic() + 120
        while encoder_samples_written(bag) < 300:          # the board resets at its 300
            assert proc.poll() is None and time.monotonic() < deadline, proc.stdout.read()
            time.sleep(0.05)
        written, still = encoder_samples_written(bag), time.monotonic()
        while time.monotonic() - still < 1.0:               # lockstep halted at the reset
            now = encoder_samples_written(bag)
            if now != written:
                written, still = now, time.monotonic()
            assert time.monotonic() < deadline
            time.sleep(0.05)
        assert probe.lifecycle('deactivate') and probe.lifecycle('activate')
        out, _ = proc.communicate(timeout=180)
    finally:
        probe.close()
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGINT)
            proc.communicate(timeout=60)
    assert proc.returncode == 3 and 'tripped during the run' in out, out
    run = _load(bag)
    hw = run.diagnostics['xytable_hw_sim: amplifiers']
    ctl = run.diagnostics['xytable_controller']
    assert hw['board_resets'] == '1' and hw['segments'] == '2', hw
    second = int(hw['segment_starts'].split()[1])
    s = run.encoder_sample
    assert s.max() > second + 500, (second, s.max())        # the second segment ran
    np.testing.assert_array_equal(np.unique(s), np.arange(s.max() + 1))  # one numbering
    assert ctl['backwards'] == '0', ctl
    # the controller re-enters and commands again (it then trips its soft travel limit,
    # y 1.0519 > 1.05 m at sample 344: the re-entry from a table stopped mid-motion, which the
    # emulator's STOP holds with its velocity; noted in issue 42's closing note, not this fix)
    after = (run.state_sample > second) & (run.status == 0)
    assert after.sum() >= 20 and np.all(np.any(run.da_command[after] != 0, axis=1))
