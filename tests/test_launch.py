"""The launch file on a full ROS 2 install (skipped where launch and ros2cli are missing, as on
the PyPI-wheel toolchain): it ends by itself and records the same run as ./xytable run."""
import os
import shutil
import subprocess

import numpy as np
import pytest

from helpers.cli import xytable

pytest.importorskip('launch')
pytest.importorskip('launch_ros')


@pytest.mark.skipif(shutil.which('ros2') is None, reason='no ros2 command')
@pytest.mark.parametrize('compose,plant', [('false', 'appendix'), ('true', 'appendix'),
                                           ('false', 'rig')])
def test_launch_file_runs_the_same_experiment_and_ends(ros_env, tmp_path, compose, plant):
    from xytable_analysis.bag_io import load_run
    bag = str(tmp_path / f'launch_{compose}')
    proc = subprocess.run(['ros2', 'launch', 'xytable_bringup', 'rig.launch.py', 'cycles:=1',
                           'seed:=5', f'compose:={compose}', f'plant:={plant}', f'bag:={bag}'],
                          env=ros_env, capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    ref = str(tmp_path / 'ref')
    xytable(['run', '--cycles', '1', '--seed', '5', '--plant', plant, '--bag', ref], ros_env,
            check=True)
    a, b = load_run(bag), load_run(ref)
    np.testing.assert_array_equal(a.encoder_counts, b.encoder_counts)
    np.testing.assert_array_equal(a.parameters, b.parameters)
    assert a.info['scenario'] == 'full-unknown-adaptive'
    assert a.info['plant'] == plant


@pytest.mark.skipif(shutil.which('ros2') is None, reason='no ros2 command')
def test_launch_leaves_the_hardware_to_ros2_lifecycle_with_autostart_false(ros_env, tmp_path):
    """autostart:=false: the hardware (a LifecycleNode) waits unconfigured; configure and
    activate through its lifecycle services (what ros2 lifecycle set calls) run the
    experiment, which then ends by itself."""
    from helpers.probe import Probe
    from xytable_analysis.bag_io import load_run
    bag = str(tmp_path / 'launch_managed')
    proc = subprocess.Popen(['ros2', 'launch', 'xytable_bringup', 'rig.launch.py', 'cycles:=1',
                             'seed:=5', 'autostart:=false', f'bag:={bag}'], env=ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    probe = Probe(ros_env)
    try:
        assert probe.lifecycle_state() == 'unconfigured'
        probe.spin_for(1.0)
        assert probe.lifecycle_state() == 'unconfigured'      # launch leaves it alone
        assert probe.lifecycle('configure') and probe.lifecycle('activate')
        out = proc.communicate(timeout=180)[0]
    finally:
        probe.close()
        if proc.poll() is None:
            proc.terminate()
            proc.wait(timeout=30)
    assert proc.returncode == 0, out[-3000:]
    run = load_run(bag)
    assert run.encoder_sample.size > 1000 and run.info['scenario'] == 'full-unknown-adaptive'
