"""Runs through the real node graph (separate processes over DDS) and their bags."""
import json
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml
from helpers.procs import children
from helpers.cli import ROOT, xytable
from helpers.runs import assert_same_streams, encoder_samples_written


def _cycles(bag, env):
    out = xytable(['analyze', bag, '--json'], env, check=True).stdout
    return json.loads(out)


def test_adaptive_full_beats_pd_tenfold_from_cycle_2(reference_runs, ros_env):
    pd = _cycles(reference_runs['pd'], ros_env)
    ad = _cycles(reference_runs['adaptive'], ros_env)
    for key in ('cycle', 'x_max_mm', 'x_rms_mm', 'y_max_mm', 'y_rms_mm'):
        assert key in ad['cycles'][0]
    c2_pd = next(c for c in pd['cycles'] if c['cycle'] == 2)
    c2_ad = next(c for c in ad['cycles'] if c['cycle'] == 2)
    assert c2_pd['y_max_mm'] / c2_ad['y_max_mm'] >= 10.0
    assert c2_pd['x_max_mm'] / c2_ad['x_max_mm'] >= 10.0
    assert ad['hardware']['late'] == '0' and ad['hardware']['missing'] == '0'


def test_same_seed_gives_identical_encoder_streams(reference_runs):
    from xytable_analysis.bag_io import load_run
    a = load_run(reference_runs['adaptive'])
    b = load_run(reference_runs['adaptive_again'])
    assert len(a.encoder_sample) > 1000
    np.testing.assert_array_equal(a.encoder_sample, b.encoder_sample)
    np.testing.assert_array_equal(a.encoder_counts, b.encoder_counts)
    np.testing.assert_array_equal(np.arange(len(a.encoder_sample)), a.encoder_sample)


def _raw_messages(bag: str) -> dict:
    """Every message's serialized bytes of a bag, per topic, in log order."""
    from mcap.reader import make_reader
    out = {}
    for name in sorted(os.listdir(bag)):
        if name.endswith('.mcap'):
            with open(os.path.join(bag, name), 'rb') as fh:
                for _schema, channel, message in make_reader(fh).iter_messages(log_time_order=True):
                    out.setdefault(channel.topic, []).append(message.data)
    return out


def test_compiled_and_python_engines_give_identical_bags(reference_runs):
    """The compiled engines (the default) of the controller and the emulator and their python
    references: the same run, message for message and byte for byte, on the sample path and
    in the record."""
    a = _raw_messages(reference_runs['adaptive'])
    b = _raw_messages(reference_runs['adaptive_again'])
    for topic in ('/table/encoder', '/table/setpoint', '/controller/state', '/table/truth'):
        assert len(a[topic]) > 1000, topic
        assert a[topic] == b[topic], topic
    assert 'engine compiled: first call' in _log(reference_runs['adaptive'], 'controller')
    assert 'engine compiled' not in _log(reference_runs['adaptive_again'], 'controller')
    assert 'plant compiled' in _log(reference_runs['adaptive'], 'hardware')
    assert 'plant python' in _log(reference_runs['adaptive_again'], 'hardware')


def _log(bag: str, label: str) -> str:
    with open(os.path.join(bag, 'xytable', f'{label}.log'), encoding='utf-8') as fh:
        return fh.read()


def test_composed_rig_is_bit_identical_to_the_process_graph(reference_runs):
    """`--compose` (every node in one process) gives the same run, message for message, and
    prints the same per-cycle table."""
    from xytable_analysis.bag_io import load_run
    a = load_run(reference_runs['adaptive'])
    c = load_run(reference_runs['adaptive_composed'])
    assert_same_streams(a, c)
    for topic in ('/controller/state', '/table/truth'):
        assert a.topics[topic] == c.topics[topic], topic
    # every published message in each bag; the same count in both, but for the repeats a
    # stall of 0.5 s or more causes (the hardware's encoder repeats, answered by the
    # controller with the setpoint it sent), which each run counts
    for run in (a, c):
        _assert_every_message_recorded(run)
    for topic, repeats in (('/table/encoder', _hw_resent), ('/table/setpoint', _ctrl_resent)):
        assert a.topics[topic] - repeats(a) == c.topics[topic] - repeats(c), topic

    def table(out):
        return out[out.index('tracking error (encoder)'):out.index('bag:')]
    assert table(reference_runs['adaptive_stdout']) == table(reference_runs['adaptive_composed_stdout'])
    assert 'rig.log' in os.listdir(os.path.join(reference_runs['adaptive_composed'], 'xytable'))
    # the progress ends with the hardware's last sample, said once, however soon the end came
    for name in ('pd', 'adaptive', 'adaptive_again', 'adaptive_composed'):
        out = reference_runs[name + '_stdout']
        assert out.count('(100 %), finished,') == 1, (name, out)


def test_cpu_is_kept_for_the_sampling_window_and_the_lifetime(reference_runs):
    """<bag>/xytable/cpu.yaml: each process' lifetime CPU, and what it took while the
    hardware sampled (start-up and teardown excluded), over that window's wall time."""
    for name, labels in (('adaptive', {'controller', 'hardware', 'recorder', 'trajectory'}),
                         ('adaptive_composed', {'rig'})):
        with open(os.path.join(reference_runs[name], 'xytable', 'cpu.yaml'),
                  encoding='utf-8') as fh:
            cpu = yaml.safe_load(fh)
        assert set(cpu['lifetime_s']) == labels, (name, cpu)
        sampling = cpu['sampling']
        # the window holds the run's samples: no faster than the in-process ping-pong's
        # ceiling (~10k round trips/s here; 50k: a sample in 20 us), and not empty
        samples = encoder_samples_written(reference_runs[name])
        assert samples > 1000 and 0.0 < samples / sampling['wall_s'] < 50_000, (name, cpu)
        assert set(sampling['cpu_s']) == labels, (name, cpu)
        for label in labels:
            assert 0.0 <= sampling['cpu_s'][label] < cpu['lifetime_s'][label], (name, label, cpu)
            # every node but the trajectory works each sample; the trajectory only at the
            # controller's requests, a few in a 200 Hz window of 0.3 s: it may take less than
            # the one clock tick (10 ms) that /proc counts CPU in
            assert label == 'trajectory' or sampling['cpu_s'][label] > 0.0, (name, label, cpu)
        # the loop is busy while it samples: the hardware's process is never idle
        busy = sampling['cpu_s']['rig' if name.endswith('composed') else 'hardware']
        assert busy / sampling['wall_s'] > 0.1, (name, cpu)


def test_a_composed_rig_never_waits_for_its_recorder(reference_runs):
    """The recorder's poll is a tick of the composed rig's one loop (HotPath.every), so the
    rig makes at most a poll period of samples between two takes: far less than the 400 the
    hardware may run ahead (recorder_lag_limit). As an executor timer it was served only at
    the executor's turn, every 50 ms, and lockstep waited for it (8000 samples/s at most)."""
    from xytable_analysis.bag_io import load_run
    hw = load_run(reference_runs['adaptive_composed']).diagnostics['xytable_hw_sim: amplifiers']
    assert hw['recorder_holds'] == '0', hw


def _hw_resent(run) -> int:
    return int(run.diagnostics['xytable_hw_sim: amplifiers']['resent'])


def _ctrl_resent(run) -> int:
    return int(run.diagnostics['xytable_controller']['setpoints_resent'])


def _assert_every_message_recorded(run) -> None:
    """A finished lockstep run's bag holds every message its hardware and controller sent:
    samples 0..n and the second FINISHED sample, plus the hardware's repeats; a setpoint for
    every sample before n, plus the controller's answers to repeats (each the same message)."""
    n = int(run.diagnostics['xytable_hw_sim: amplifiers']['sample'])
    assert run.topics['/table/encoder'] == n + 2 + _hw_resent(run)
    assert run.topics['/table/setpoint'] == n + _ctrl_resent(run)
    np.testing.assert_array_equal(run.encoder_sample, np.arange(n + 1))
    np.testing.assert_array_equal(run.state_sample, np.arange(n))


def test_every_bag_has_the_hardware_final_diagnostics(reference_runs):
    """The recorder is ready only once the hardware's and the controller's /diagnostics
    publishers are matched: every bag ends with the emulator's 'finished' report."""
    from xytable_analysis.bag_io import load_run
    for name in ('pd', 'adaptive', 'adaptive_again', 'adaptive_composed'):
        run = load_run(reference_runs[name])
        hw = run.diagnostics.get('xytable_hw_sim: amplifiers')
        assert hw is not None and hw['_message'] == 'finished', (name, hw)
        assert 'xytable_controller' in run.diagnostics, name


def test_bag_is_rosbag2_mcap_and_readable_by_rosbags_and_mcap(reference_runs):
    bag = reference_runs['adaptive']
    with open(os.path.join(bag, 'metadata.yaml')) as fh:
        meta = yaml.safe_load(fh)['rosbag2_bagfile_information']
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
    assert meta['custom_data']['scenario'] == 'full-unknown-adaptive'
    assert json.loads(meta['custom_data']['seed']) == 5
    topics = {t['topic_metadata']['name']: t for t in meta['topics_with_message_count']}
    for name in ('/clock', '/table/encoder', '/table/setpoint', '/trajectory/reference',
                 '/controller/state', '/table/truth', '/diagnostics'):
        assert topics[name]['message_count'] > 0, name
        assert topics[name]['topic_metadata']['type_description_hash'].startswith('RIHS01_')
    from rosbags.highlevel import AnyReader
    from pathlib import Path
    with AnyReader([Path(bag)]) as reader:
        n_rosbags = sum(1 for _ in reader.messages())
    from mcap.reader import make_reader
    from mcap.well_known import MessageEncoding
    mcap_file = [f for f in os.listdir(bag) if f.endswith('.mcap')][0]
    with open(os.path.join(bag, mcap_file), 'rb') as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        schemas = {s.name: s.encoding for s in summary.schemas.values()}
        channels = list(summary.channels.values())
        n_mcap = sum(1 for _ in reader.iter_messages())
    assert n_rosbags == n_mcap == sum(t['message_count'] for t in topics.values())
    assert schemas['xytable_msgs/msg/ControllerState'] == 'ros2msg'
    assert all(c.message_encoding == MessageEncoding.CDR for c in channels)
    assert all('offered_qos_profiles' in c.metadata for c in channels)
    # decode a message with the bag's own schema through rclpy as a third reader
    from rclpy.serialization import deserialize_message
    from xytable_msgs.msg import EncoderSample
    with open(os.path.join(bag, mcap_file), 'rb') as fh:
        for schema, channel, message in make_reader(fh).iter_messages(topics=['/table/encoder']):
            msg = deserialize_message(message.data, EncoderSample)
            assert msg.sample_period_ns == 5_000_000
            break


def test_analyze_plots_and_compares(reference_runs, ros_env, tmp_path):
    out = xytable(['analyze', reference_runs['pd'], reference_runs['adaptive'], '--plot',
                   str(tmp_path)], ros_env, check=True).stdout
    assert 'pd' in out and 'full-unknown-adaptive' in out and 'cycle 2' in out
    pngs = sorted(p.name for p in tmp_path.iterdir())
    assert 'cycles.png' in pngs and any('error_cycle2' in p for p in pngs)
    for p in tmp_path.iterdir():
        assert p.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    js = json.loads(xytable(['analyze', reference_runs['pd'], reference_runs['adaptive'],
                             '--json'], ros_env, check=True).stdout)
    assert isinstance(js, list) and len(js) == 2


def test_killed_recorder_bag_is_repaired_with_bounded_loss(ros_env, tmp_path):
    """SIGKILL of the recorder once the run has passed KILL_AT samples (the supervisor's progress
    line; not the file's size: under load the reference chunks fill the file before the encoder
    stream does). Repair recovers all but the recorder's lag and one flush period."""
    kill_at = 2000
    bag = str(tmp_path / 'killed')
    proc = subprocess.Popen([sys.executable, '-m', 'xytable_bringup.cli', 'run', '--cycles', '10',
                             '--bag', bag, '--seed', '2',
                             '--set', f'hw_sim.pause_at_sample={kill_at}'],   # held there
                            cwd=ROOT, env=ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    from helpers.probe import Probe
    killed = False
    head = []
    probe = Probe(ros_env)                 # the held hardware goes on without its recorder
    try:
        for line in proc.stdout:
            head.append(line)
            m = re.search(r'\] sample (\d+)/', line)
            if m and int(m.group(1)) >= kill_at:
                assert probe.lifecycle_state() == 'active'   # found before the kill
                pids = [pid for pid, cmd in children(proc).items() if b'recorder_node' in cmd]
                for pid in pids:
                    os.kill(pid, signal.SIGKILL)
                killed = bool(pids)
                break
        if killed:
            probe.trigger('resume')
    finally:
        probe.close()
    out, _ = proc.communicate(timeout=120)
    out = ''.join(head) + out
    assert killed, out
    assert proc.returncode != 0
    assert 'recorder node died' in out and 'repair' in out
    assert not os.path.exists(os.path.join(bag, 'metadata.yaml'))
    from xytable_analysis.bag_io import BagError, load_run
    with pytest.raises(BagError, match=r'no metadata.yaml.*the recorder was killed.*repair'):
        load_run(bag)
    rep = xytable(['repair', bag], ros_env, check=True).stdout
    # measured against what the recorder said it had on disk at its last flush
    assert 'written according to recorder_progress.yaml' in rep, rep
    assert 'loss: none of what recorder_progress.yaml counts' in rep, rep
    from xytable_analysis.bag_io import load_run
    run = load_run(bag)
    n = len(run.encoder_sample)
    # Loss bound: the recorder's lag (recorder_lag_limit, 400) and one flush period (0.25 s at
    # < 1,500 samples/s); everything before that is in complete chunks.
    assert n >= kill_at - 400 - 400, n
    np.testing.assert_array_equal(run.encoder_sample, np.arange(n))   # no hole before the loss
    assert xytable(['repair', bag], ros_env).stdout.strip().endswith('nothing to do')


def test_adapted_parameters_seed_the_next_run(ros_env, tmp_path):
    """The controller saves its estimates at shutdown; a run started from them is good at once."""
    saved = tmp_path / 'theta.yaml'
    first = str(tmp_path / 'first')
    xytable(['run', '--cycles', '2', '--bag', first, '--set',
             f'controller.save_parameters_file={saved}'], ros_env, check=True)
    data = yaml.safe_load(saved.read_text())
    assert len(data['parameters']) == 18 and data['names'][0] == 'theta_1_x_kg'
    assert 40.0 < data['parameters'][0] < 53.0          # x inertia learnt from 0 (true 46.5)
    second = str(tmp_path / 'second')
    xytable(['run', '--cycles', '1', '--bag', second, '--set',
             f'controller.initial_parameters_file={saved}'], ros_env, check=True)
    c1_cold = _cycles(first, ros_env)['cycles'][0]['y_max_mm']
    c1_warm = _cycles(second, ros_env)['cycles'][0]['y_max_mm']
    assert c1_warm < 0.3 * c1_cold


def test_ctrl_c_stops_everything_and_closes_the_bag(ros_env, tmp_path):
    bag = str(tmp_path / 'interrupted')
    proc = subprocess.Popen([sys.executable, '-m', 'xytable_bringup.cli', 'run', '--cycles', '20',
                             '--bag', bag, '--set', 'hw_sim.pause_at_sample=200'], cwd=ROOT,
                            env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    deadline = time.monotonic() + 60          # held at sample 200: Ctrl-C lands mid-run
    while time.monotonic() < deadline and encoder_samples_written(bag) < 201:
        time.sleep(0.05)
    children = subprocess.run(['pgrep', '-P', str(proc.pid)], capture_output=True,
                              text=True).stdout.split()
    assert len(children) >= 4
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 130, out
    assert 'interrupted' in out
    assert os.path.exists(os.path.join(bag, 'metadata.yaml'))     # closed, not left for repair
    for pid in children:
        assert not os.path.exists(f'/proc/{pid}') or open(f'/proc/{pid}/stat').read().split()[2] == 'Z'
    from xytable_analysis.bag_io import load_run
    assert len(load_run(bag).encoder_sample) > 100


def test_no_message_lost_at_1khz(ros_env, tmp_path):
    """Lockstep at 1 kHz with the recorder in the loop's flow control: every sample of every
    per-sample topic is in the bag."""
    from xytable_analysis.bag_io import load_run
    bag = str(tmp_path / 'khz')
    xytable(['run', '--cycles', '1', '--sample-rate', '1000', '--bag', bag], ros_env, check=True)
    run = load_run(bag)
    n = int(run.diagnostics['xytable_hw_sim: amplifiers']['sample'])
    assert n > 6000
    _assert_every_message_recorded(run)           # encoder 0..n, state 0..n-1, repeats counted
    np.testing.assert_array_equal(run.truth_sample, np.arange(n + 1))
    assert run.topics['/clock'] >= n + 1
    total = int(run.info['total_samples'])
    np.testing.assert_array_equal(run.ref_sample, np.arange(total))   # every reference chunk
    assert run.topics['/diagnostics'] >= 3
