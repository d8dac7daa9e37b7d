"""One typed parameter schema per node: the node declares from it, its packaged YAML fits it,
and ./xytable run checks --set against it with the node's own message, before anything
starts."""
import os
import subprocess

import pytest

from xytable_contract.params import check_overrides, Param


def _packaged(package, name, node):
    from ament_index_python.packages import get_package_share_directory
    from xytable_control.param_files import load_param_file
    return load_param_file(os.path.join(get_package_share_directory(package), 'config', name), node)


def _schemas():
    from xytable_bag.params import RECORDER_PARAMS
    from xytable_control.identify_settings import identify_schema
    from xytable_control.schemas import controller_schema, trajectory_schema
    from xytable_driver.params import driver_schema
    from xytable_hw_sim.params import emulator_schema
    return {'emulator': emulator_schema(), 'driver': driver_schema(), 'recorder': RECORDER_PARAMS,
            'controller': controller_schema(), 'trajectory': trajectory_schema(),
            'identify': identify_schema()}


@pytest.mark.parametrize('package,name,node,schema', [
    ('xytable_hw_sim', 'hw_sim.yaml', 'xytable_hw_sim', 'emulator'),
    ('xytable_control', 'controller.yaml', 'xytable_controller', 'controller'),
    ('xytable_control', 'trajectory.yaml', 'xytable_trajectory', 'trajectory'),
    ('xytable_control', 'identify.yaml', 'xytable_identify', 'identify')])
def test_packaged_yaml_fits_the_schema(package, name, node, schema):
    check_overrides(node, _schemas()[schema], _packaged(package, name, node))


def test_schema_checks_type_range_choices_and_names():
    p = Param('rate', 200.0, 'sample rate [Hz]', 100.0, 2000.0)
    assert p.check('n', 500) == 500.0 and isinstance(p.check('n', 500), float)
    for bad, words in ((5000.0, 'out of range'), (float('nan'), 'not finite'), ('x', 'wrong type'),
                       (True, 'wrong type')):
        with pytest.raises(ValueError, match=words):
            p.check('n', bad)
    with pytest.raises(ValueError, match='not one of'):
        Param('mode', 'pd', 'mode', choices=('pd', 'fixed')).check('n', 'bogus')
    with pytest.raises(ValueError, match=r"unknown parameter\(s\) nope; known: rate"):
        check_overrides('n', [p], {'nope': 1})
    names = {s: {q.name for q in v} for s, v in _schemas().items()}
    assert {'clock_mode', 'sample_rate_hz', 'max_samples'} <= names['emulator'] & names['driver']


def test_run_checks_sets_with_the_nodes_message_before_starting(ros_env):
    """An int for a float parameter is taken; a bad value is refused by prepare() with the
    message the node itself gives for the same override."""
    from xytable_bringup.graph.run import prepare, RunError, RunSpec
    prep = prepare(RunSpec(sets=['controller.reference_horizon_s=5', 'hw_sim.seed=7']))
    assert prep.params['xytable_controller']['reference_horizon_s'] == 5.0
    with pytest.raises(RunError) as err:
        prepare(RunSpec(sets=['hw_sim.travel_limits_m=[0.3, 1.3, 0.3, 9.0]']))
    assert err.value.code == 2 and "'travel_limits_m'" in str(err.value) and 'out of range' in str(err.value)
    with pytest.raises(RunError, match='unknown parameter'):       # a real board's table
        prepare(RunSpec(sets=['hw_sim.plant.x.mass_kg=60'], hardware='driver',
                        port='/dev/ttyUSB0'))
    emulated = prepare(RunSpec(sets=['hw_sim.plant.x.mass_kg=60'], hardware='driver'))
    assert emulated.params['xytable_hw_sim']['plant.x.mass_kg'] == 60.0   # the board's
    from xytable_bringup.graph.nodes import executable
    node = subprocess.run([executable('xytable_hw_sim', 'sim_node'), '--ros-args', '-p',
                           'travel_limits_m:=[0.3, 1.3, 0.3, 9.0]'], env=ros_env,
                          capture_output=True, text=True, timeout=60)
    assert node.returncode == 2
    ours = str(err.value).split('configuration refused: ', 1)[1]
    assert ours in node.stderr, (ours, node.stderr[-1000:])


def test_scenarios_are_data_that_fit_the_controller_schema():
    """One YAML per paper case, installed to share/ (the launch file and ./xytable run read
    the same files); each one's overrides pass the controller's schema."""
    from xytable_bringup.graph.scenarios import default_scenario, load_scenarios, scenario_dir
    from xytable_control.schemas import controller_schema
    scenarios = load_scenarios()
    assert len(scenarios) == 10 and default_scenario() == 'full-unknown-adaptive'
    assert scenario_dir().endswith(os.path.join('share', 'xytable_bringup', 'scenarios'))
    for name, (_desc, overrides) in scenarios.items():
        check_overrides(f'scenario {name}', controller_schema(), overrides)


def test_ints_in_a_list_of_floats_are_taken_as_floats():
    """``--set hw_sim.travel_limits_m=[0, 1, 0, 1]`` means floats, as a scalar int does; a
    boolean is not a number there."""
    p = Param('limits', [0.3, 1.3], 'limits [m]', -1.0, 3.0)
    assert p.check('n', [0, 1]) == [0.0, 1.0]
    assert all(isinstance(v, float) for v in p.check('n', [0, 1]))
    with pytest.raises(ValueError, match='wrong type'):
        p.check('n', [True, 1.0])
