"""`ros2 run` of each node with its packaged configuration ends by itself: the run's length
reaches the hardware through the contract (table/run_end, said by the controller from the
reference), not from a supervisor's max_samples."""
import os
import signal
import subprocess
import time

from xytable_bringup.graph.nodes import executable


def _config(package: str, name: str) -> str:
    from ament_index_python.packages import get_package_share_directory
    return os.path.join(get_package_share_directory(package), 'config', name)


def _total_samples() -> int:
    """The packaged trajectory's length, from its pure core."""
    from xytable_control.settings import default_trajectory_params, trajectory_params_from_params
    from xytable_control.trajectory import total_samples
    params = default_trajectory_params()          # the packaged trajectory.yaml
    return total_samples(trajectory_params_from_params(params), 1.0 / params['sample_rate_hz'])


def test_nodes_with_their_packaged_configs_end_by_themselves(ros_env, tmp_path):
    from xytable_analysis.bag_io import load_run
    bag = str(tmp_path / 'bag')
    logs = {}
    procs = {}

    def start(label, package, exe, args):
        logs[label] = open(tmp_path / f'{label}.log', 'w+', encoding='utf-8')
        procs[label] = subprocess.Popen([executable(package, exe), '--ros-args', *args],
                                        env=ros_env, stdout=logs[label], stderr=subprocess.STDOUT)
    try:
        start('recorder', 'xytable_bag', 'recorder_node', ['-p', f'bag_path:={bag}'])
        deadline = time.monotonic() + 30
        while 'recording' not in (tmp_path / 'recorder.log').read_text() and time.monotonic() < deadline:
            time.sleep(0.1)
        start('trajectory', 'xytable_control', 'trajectory_node',
              ['--params-file', _config('xytable_control', 'trajectory.yaml')])
        start('controller', 'xytable_control', 'controller_node',
              ['--params-file', _config('xytable_control', 'controller.yaml')])
        # the README's way to record an unsupervised run whole: the emulator starts sampling
        # once the controller and the recorder subscribe to its encoder stream
        start('emulator', 'xytable_hw_sim', 'sim_node',
              ['--params-file', _config('xytable_hw_sim', 'hw_sim.yaml'),
               '-p', 'required_subscribers:=2'])
        for label in ('emulator', 'controller', 'trajectory', 'recorder'):
            try:
                code = procs[label].wait(timeout=120)
            except subprocess.TimeoutExpired:
                # every thread's stack to its log (the nodes' faulthandler on SIGUSR1), then fail
                procs[label].send_signal(signal.SIGUSR1)
                time.sleep(1.0)
                code = 'still running after 120 s; its threads: see the log'
            assert code == 0, (label, code, (tmp_path / f'{label}.log').read_text()[-6000:])
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()
        for fh in logs.values():
            fh.close()
    n = _total_samples()
    emulator_log = (tmp_path / 'emulator.log').read_text()
    assert f'finished after {n} samples (end of the run)' in emulator_log, emulator_log[-2000:]
    run = load_run(bag)
    assert set(range(n)) <= set(run.encoder_sample.tolist())   # every sample of the run
    assert run.diagnostics['xytable_hw_sim: amplifiers']['_message'] == 'finished'


def test_recorder_reads_sample_and_status_from_the_cdr_of_an_encoder_sample():
    """The recorder ends at the hardware's FINISHED sample, read from the CDR without
    deserialising (any frame_id length: the alignment after it differs)."""
    from rclpy.serialization import serialize_message
    from xytable_bag.cdr_peek import encoder_sample
    from xytable_msgs.msg import EncoderSample
    for frame_id in ('', 'x', 'xytable', 'a_longer_frame_name'):
        msg = EncoderSample(sample=123456789, sample_period_ns=5_000_000, x_counts=-7,
                            y_counts=9, status=EncoderSample.STATUS_FINISHED)
        msg.header.frame_id = frame_id
        assert encoder_sample(serialize_message(msg)) == (123456789, EncoderSample.STATUS_FINISHED)
