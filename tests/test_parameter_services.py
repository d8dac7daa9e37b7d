"""A parameter set while a node runs, through the parameter services that ``ros2 param set``
calls: every xytable parameter is fixed for a run, so ROS refuses the set (read-only) and the
value stays what the node started with. (Before, ``ros2 param set`` answered "successful" and
nothing changed.)"""
import os
import subprocess
import time

import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, GetParameters, SetParameters

from xytable_bringup.graph import executable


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


@pytest.mark.parametrize('node_name,package,exe,config,param,value', [
    ('xytable_controller', 'xytable_control', 'controller_node', 'controller.yaml',
     'omega_c_rad_s', 30.0),
    ('xytable_hw_sim', 'xytable_hw_sim', 'sim_node', 'hw_sim.yaml', 'sample_rate_hz', 1000.0),
])
def test_a_set_while_running_is_refused_as_read_only(ros_env, tmp_path, node_name, package, exe,
                                                     config, param, value):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    log = open(tmp_path / 'node.log', 'w+', encoding='utf-8')
    # the node alone: it waits for the rest of the graph (no reference, no controller), alive
    proc = subprocess.Popen([executable(package, exe), '--ros-args', '--params-file',
                             _config(package, config)], env=ros_env, stdout=log,
                            stderr=subprocess.STDOUT)
    rclpy.init(domain_id=int(ros_env['ROS_DOMAIN_ID']))
    try:
        node = rclpy.create_node('param_probe')
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        get = GetParameters.Request(names=[param])
        before = _call(node, executor, GetParameters, f'/{node_name}/get_parameters', get)
        assert len(before.values) == 1 and before.values[0].type == ParameterType.PARAMETER_DOUBLE
        start_value = before.values[0].double_value
        assert start_value != value

        desc = _call(node, executor, DescribeParameters, f'/{node_name}/describe_parameters',
                     DescribeParameters.Request(names=[param]))
        assert desc.descriptors[0].read_only, desc.descriptors[0]

        new = Parameter(name=param, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                         double_value=value))
        answer = _call(node, executor, SetParameters, f'/{node_name}/set_parameters',
                       SetParameters.Request(parameters=[new]))
        assert len(answer.results) == 1
        assert not answer.results[0].successful
        assert 'read-only' in answer.results[0].reason, answer.results[0].reason

        after = _call(node, executor, GetParameters, f'/{node_name}/get_parameters', get)
        assert after.values[0].double_value == start_value
        assert proc.poll() is None, (tmp_path / 'node.log').read_text()[-2000:]
        node.destroy_node()
    finally:
        rclpy.shutdown()
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        log.close()
