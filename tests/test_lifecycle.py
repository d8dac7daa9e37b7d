"""The hardware as a managed (lifecycle) node, driven through its lifecycle services (what
``ros2 lifecycle get`` and ``ros2 lifecycle set`` call): a run started unconfigured waits for
configure and activate; a fault latched in realtime holds zero current until deactivate ->
activate, which starts a second segment of the run without restarting any process, and the
controller re-enters the reference from where the table stands; a configure that cannot pass
is refused with its reason, and shutdown ends the node."""
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
from helpers.cli import ROOT
from helpers.probe import Probe
from helpers.procs import children
from helpers.runs import encoder_samples_written

RUN = ['run', '--mode', 'realtime', '--scenario', 'full-adaptive', '--cycles', '5', '--seed',
       '3']
STOPPED_S = 0.4         # the controller's process stopped this long: the watchdog (50 ms) trips
INACTIVE_S = 2.0        # inactive this long: beyond the controller's hardware_timeout_s (1 s)
AFTER_MM = 2.0          # true tracking error bound once the re-entry is over [mm]


def _lines(proc, out):
    for line in proc.stdout:
        out.append(line)


def _stop(proc) -> None:
    """A process the test left running (it failed) is stopped: its domain is reused by the
    next suite, where a stale node would answer in its place."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


def _wait(predicate, timeout, what):
    """Until predicate(); ``what()`` says what did not happen."""
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, what()
        time.sleep(0.05)


def test_a_realtime_fault_is_reset_by_deactivate_activate_and_a_second_segment_runs(
        ros_env, tmp_path):
    from xytable_analysis.bag_io import load_run
    bag = str(tmp_path / 'segments')
    proc = subprocess.Popen([sys.executable, '-m', 'xytable_bringup.cli', *RUN, '--bag', bag,
                             '--set', 'xytable_hw_sim.autostart=false'], cwd=ROOT, env=ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    out: list[str] = []
    threading.Thread(target=_lines, args=(proc, out), daemon=True).start()
    probe = Probe(ros_env)
    try:
        assert probe.lifecycle_state() == 'unconfigured'
        assert not probe.lifecycle('activate')          # not a transition of unconfigured
        probe.spin_for(1.0)
        assert encoder_samples_written(bag) == 0        # nothing samples before activate
        assert probe.lifecycle('configure') and probe.lifecycle_state() == 'inactive'
        assert probe.lifecycle('activate') and probe.lifecycle_state() == 'active'
        _wait(lambda: encoder_samples_written(bag) >= 300, 120,
              lambda: 'sampling never started: ' + ''.join(out))
        nodes = set(children(proc))
        ctl = next(p for p, cmd in children(proc).items() if b'controller_node' in cmd)
        os.kill(ctl, signal.SIGSTOP)                    # the fault: the controller is silent
        time.sleep(STOPPED_S)
        os.kill(ctl, signal.SIGCONT)
        probe.spin_for(1.0)
        assert probe.lifecycle('deactivate') and probe.lifecycle_state() == 'inactive'
        written = encoder_samples_written(bag)
        probe.spin_for(INACTIVE_S)                      # not sampling, and not a stall
        assert encoder_samples_written(bag) <= written + 60   # at most a flush behind
        assert proc.poll() is None, ''.join(out)
        assert probe.lifecycle('activate') and probe.lifecycle_state() == 'active'
        assert set(children(proc)) == nodes             # no process was restarted
        proc.wait(timeout=300)
    finally:
        probe.close()
        _stop(proc)
    text = ''.join(out)
    # a fault happened in the run: ./xytable run says so (exit 3), the bag has everything
    assert proc.returncode == 3 and 'tripped during the run' in text, text

    log = open(os.path.join(bag, 'xytable', 'hardware.log'), encoding='utf-8').read()
    assert log.count('configure:') == 1, log[-3000:]
    run = load_run(bag)
    hw = run.diagnostics['xytable_hw_sim: amplifiers']
    assert hw['segments'] == '2', hw
    second = int(hw['segment_starts'].split()[1])
    status = run.encoder_status
    fault = run.encoder_sample[status == 1]
    assert fault.size and fault.min() < second and fault.max() < second   # cleared at the start
    after = run.encoder_sample >= second
    assert np.all(status[after][:-1] == 0)              # OK to the end (FINISHED last)
    assert run.encoder_sample[after].size > 4 * int(1.0 / run.sample_period_s)

    ctl_diag = run.diagnostics['xytable_controller']
    assert ctl_diag['rejoins'] == '1', ctl_diag
    rejoin = int(ctl_diag['rejoin_samples'])
    assert second <= rejoin <= second + 10, (second, rejoin)
    assert 'SAFETY TRIP' not in open(os.path.join(bag, 'xytable', 'controller.log'),
                                     encoding='utf-8').read()
    # commanding again: the table follows the reference once the re-entry is over
    duration = float(ctl_diag['rejoin_duration_s'])
    assert 0.5 <= duration < 10.0, duration
    settled = rejoin + int((duration + 0.5) / run.sample_period_s)
    ref = dict(zip(run.ref_sample.tolist(), run.ref_position.tolist()))
    rows = [(s, p) for s, p in zip(run.truth_sample.tolist(), run.truth_position.tolist())
            if s >= settled and s in ref]
    assert len(rows) > int(2.0 / run.sample_period_s), len(rows)
    err = np.array([np.subtract(ref[s], p) for s, p in rows])
    assert np.max(np.abs(err)) * 1e3 < AFTER_MM, np.max(np.abs(err), axis=0)
    moving = run.state_sample >= settled
    assert np.any(run.da_command[moving] != 0)
    # ./xytable analyze evaluates the second segment: a path cycle wholly in it has its row
    from xytable_analysis.metrics import cycles_from_encoder, faulted_cycles
    from xytable_contract.codes import REFERENCE_PATH
    path = run.ref_phase == REFERENCE_PATH
    inside = [c for c in set(run.ref_cycle[path].tolist())
              if run.ref_sample[path & (run.ref_cycle == c)].min() >= settled
              and run.ref_sample[path & (run.ref_cycle == c)].max() <= run.encoder_sample.max()]
    assert inside, 'no whole path cycle in the second segment'
    rows = {r['cycle']: r for r in cycles_from_encoder(run)}
    assert all(c in rows and not rows[c].get('faulted') for c in inside), (
        inside, faulted_cycles(run), rows)
    # the stop before it was real: the fault's zero current left the table off the reference
    ctl_log = open(os.path.join(bag, 'xytable', 'controller.log'), encoding='utf-8').read()
    assert 'rejoining the reference' in ctl_log, ctl_log[-3000:]


def test_a_configure_that_cannot_pass_is_refused_and_shutdown_ends_the_node(ros_env, tmp_path):
    proc = subprocess.Popen([sys.executable, '-m', 'xytable_hw_sim.sim_node', '--ros-args',
                             '-p', 'autostart:=false',
                             '-p', 'initial_position_m:=[0.8, 0.8, 0.8]'], cwd=ROOT,
                            env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    out: list[str] = []
    threading.Thread(target=_lines, args=(proc, out), daemon=True).start()
    probe = Probe(ros_env)
    try:
        assert probe.lifecycle_state() == 'unconfigured'
        assert not probe.lifecycle('configure')
        assert probe.lifecycle_state() == 'unconfigured'
        _wait(lambda: any('configure refused' in line for line in out), 30, lambda: ''.join(out))
        assert probe.lifecycle('shutdown')
        proc.wait(timeout=30)
    finally:
        probe.close()
        _stop(proc)
    text = ''.join(out)
    assert proc.returncode == 0, text
    assert 'initial_position_m' in text and 'needs exactly 2 values' in text, text
