"""A parameter set while a node runs, through the parameter services that ``ros2 param set``
calls: a parameter fixed for a run is refused by ROS (read-only) and the value stays what the
node started with (before, ``ros2 param set`` answered "successful" and nothing changed); a
tunable one is checked with its schema and taken (tests/test_live_control.py: applied at a
sample boundary and recorded)."""
import contextlib
import os
import subprocess
import time

import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, GetParameters, SetParameters

from helpers.procs import stop
from xytable_bringup.graph.nodes import executable


def _config(package: str, name: str) -> str:
    from ament_index_python.packages import get_package_share_directory
    return os.path.join(get_package_share_directory(package), 'config', name)


def _call(node, executor, srv_type, name, request, timeout=30.0):
    client = node.create_client(srv_type, name)
    deadline = time.monotonic() + timeout
    while not client.wait_for_service(timeout_sec=0.2):
        assert time.monotonic() < deadline, f'no service {name}'
    future = client.call_async(request)
    executor.spin_until_future_complete(future, timeout_sec=timeout)
    assert future.done(), f'{name}: no answer within {timeout} s'
    return future.result()


def _double(name, value):
    return Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                     double_value=value))


@contextlib.contextmanager
def _running(ros_env, tmp_path, package, exe, config):
    """The node alone (it waits for the rest of the graph, alive) and a probe node."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    log = open(tmp_path / 'node.log', 'w+', encoding='utf-8')
    proc = subprocess.Popen([executable(package, exe), '--ros-args', '--params-file',
                             _config(package, config)], env=ros_env, stdout=log,
                            stderr=subprocess.STDOUT)
    rclpy.init(domain_id=int(ros_env['ROS_DOMAIN_ID']))
    try:
        node = rclpy.create_node('param_probe')
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        yield lambda *args: _call(node, executor, *args)
        assert proc.poll() is None, (tmp_path / 'node.log').read_text()[-2000:]
        node.destroy_node()
    finally:
        rclpy.shutdown()
        stop(proc)
        log.close()


@pytest.mark.parametrize('node_name,package,exe,config,param,value', [
    ('xytable_controller', 'xytable_control', 'controller_node', 'controller.yaml',
     'initial_fraction', 0.5),
    ('xytable_hw_sim', 'xytable_hw_sim', 'sim_node', 'hw_sim.yaml', 'sample_rate_hz', 1000.0),
])
def test_a_set_while_running_is_refused_as_read_only(ros_env, tmp_path, node_name, package, exe,
                                                     config, param, value):
    with _running(ros_env, tmp_path, package, exe, config) as call:
        get = GetParameters.Request(names=[param])
        before = call(GetParameters, f'/{node_name}/get_parameters', get)
        assert len(before.values) == 1 and before.values[0].type == ParameterType.PARAMETER_DOUBLE
        start_value = before.values[0].double_value
        assert start_value != value
        desc = call(DescribeParameters, f'/{node_name}/describe_parameters',
                    DescribeParameters.Request(names=[param]))
        assert desc.descriptors[0].read_only, desc.descriptors[0]
        answer = call(SetParameters, f'/{node_name}/set_parameters',
                      SetParameters.Request(parameters=[_double(param, value)]))
        assert len(answer.results) == 1
        assert not answer.results[0].successful
        assert 'read-only' in answer.results[0].reason, answer.results[0].reason
        after = call(GetParameters, f'/{node_name}/get_parameters', get)
        assert after.values[0].double_value == start_value


def test_a_tunable_set_is_checked_with_its_schema_and_taken(ros_env, tmp_path):
    name = '/xytable_controller'
    with _running(ros_env, tmp_path, 'xytable_control', 'controller_node',
                  'controller.yaml') as call:
        desc = call(DescribeParameters, f'{name}/describe_parameters',
                    DescribeParameters.Request(names=['omega_c_rad_s', 'beta_c']))
        assert not any(d.read_only for d in desc.descriptors)

        def set_(param, value):
            return call(SetParameters, f'{name}/set_parameters',
                        SetParameters.Request(parameters=[_double(param, value)])).results[0]
        bad = set_('beta_c', 50.0)                 # beyond the schema's [0.05, 5.0]
        assert not bad.successful and 'beta_c' in bad.reason, bad.reason
        ok = set_('omega_c_rad_s', 40.0)
        assert ok.successful, ok.reason
        got = call(GetParameters, f'{name}/get_parameters',
                   GetParameters.Request(names=['omega_c_rad_s', 'beta_c']))
        assert [v.double_value for v in got.values] == [40.0, 0.7]
