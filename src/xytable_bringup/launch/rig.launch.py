"""The rig's node graph for ``ros2 launch xytable_bringup rig.launch.py`` (a full ROS install).

The same run as ``./xytable run``: the parameters come from the same ``prepare()`` (scenario,
sample rate, cycles, ``set:=`` overrides), written to parameter files, and the same
executables. The run ends through the hardware contract: the controller tells the hardware
the run's length on ``table/run_end``. Arguments::

    scenario:=full-unknown-adaptive  cycles:=4  mode:=lockstep|realtime  sample_rate_hz:=200
    seed:=1
    bag:=runs/<name>  hardware:=emulator|driver|...  port:=/dev/ttyUSB0 (a kind with a board)
    plant:=appendix|rig     (the emulated table: the paper's model, or the real rig's dynamics)
    compose:=false|true     (true: every node in one process, rig_container)
    rt_priority:=50  cpu_latency_us:=0   (realtime: the sample loop's scheduling, as ./xytable run)
    set:="controller.mode=pd;hw_sim.ripple_enabled=false"
    live:=8765              (a live view: Foxglove WebSocket server on that port; 0: none)
    autostart:=true|false   (the hardware is a LifecycleNode: true, launch configures and
                             activates it through its transition events; false, it stays
                             unconfigured for ros2 lifecycle set)

Every node exits by itself at the end of the run (the recorder last, once it closed the bag),
and launch ends with them. Ctrl-C stops them; the hardware goes to zero current. Composed
(compose:=true), the hardware in the container configures and activates itself (autostart).
"""
import tempfile

import lifecycle_msgs.msg
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessStart
from launch.events import matches_action
from launch_ros.actions import LifecycleNode, Node
from launch_ros.event_handlers import OnStateTransition
from launch_ros.events.lifecycle import ChangeState
from xytable_bringup.graph.hardware_kinds import (board_kinds, choices_text, DEFAULT as DEFAULT_HARDWARE,
                                            HARDWARE_LABEL, hardware_kind)
from xytable_bringup.graph.scenarios import default_scenario, load_scenarios
from xytable_contract.codes import DEFAULT_SAMPLE_RATE_HZ, SAMPLE_RATE_MAX_HZ, SAMPLE_RATE_MIN_HZ

ARGS = {
    'scenario': (default_scenario(), 'paper case: a file of share/xytable_bringup/scenarios/ '
                 f'({", ".join(load_scenarios())})'),
    'cycles': ('4', 'number of 3.5 s cycles'),
    'mode': ('lockstep', 'lockstep | realtime'),
    'sample_rate_hz': (f'{DEFAULT_SAMPLE_RATE_HZ:g}',
                       f'sample rate [Hz], {SAMPLE_RATE_MIN_HZ:g} .. {SAMPLE_RATE_MAX_HZ:g}'),
    'seed': ('1', 'torque-ripple seed'),
    'bag': ('', 'bag directory to create (default runs/<time>_<scenario>_s<seed>)'),
    'hardware': (DEFAULT_HARDWARE, choices_text()),
    'plant': ('appendix', 'the emulated table: appendix (the paper\'s model) | rig (the real '
              'rig\'s dynamics, xytable_hw_sim/config/plants/rig.yaml)'),
    'port': ('', f'the board port (required with hardware:={board_kinds()})'),
    'compose': ('false', 'true: all nodes in one process (rig_container)'),
    'rt_priority': ('50', 'realtime: SCHED_FIFO priority of hardware and controller (0: off)'),
    'cpu_latency_us': ('0', 'realtime: CPU wake-up latency bound held while they run [us] '
                       '(-1: leave idling to the OS)'),
    'set': ('', 'NODE.PARAM=VALUE overrides, separated by ";"'),
    'live': ('0', 'Foxglove WebSocket port of a live view of the run (0: none)'),
    'autostart': ('true', 'true: launch configures and activates the hardware (a LifecycleNode) '
                  'through its transition events; false: it waits unconfigured for '
                  'ros2 lifecycle set /xytable_hw_sim configure'),
}


def _managed_hardware(package: str, executable: str, env: dict, parameters: list,
                      drive: bool) -> list:
    """The hardware as a LifecycleNode (autostart false), configured once its process is up
    and activated once configure has brought it to inactive, both through ChangeState events
    (a later deactivate is the user's: nothing re-activates it)."""
    from xytable_contract.codes import HARDWARE_NODE
    hw = LifecycleNode(package=package, executable=executable, name=HARDWARE_NODE, namespace='',
                       output='screen', additional_env=env,
                       parameters=[*parameters, {'autostart': False}])
    if not drive:
        return [hw]

    def transition(transition_id):
        return EmitEvent(event=ChangeState(lifecycle_node_matcher=matches_action(hw),
                                           transition_id=transition_id))
    return [
        RegisterEventHandler(OnProcessStart(
            target_action=hw,
            on_start=[transition(lifecycle_msgs.msg.Transition.TRANSITION_CONFIGURE)])),
        RegisterEventHandler(OnStateTransition(
            target_lifecycle_node=hw, start_state='configuring', goal_state='inactive',
            entities=[transition(lifecycle_msgs.msg.Transition.TRANSITION_ACTIVATE)])),
        hw,
    ]


def _nodes(context):
    from xytable_bringup.graph.run import prepare, realtime_env, RunSpec
    from xytable_bag.params import RECORDER_NODE
    from xytable_contract.codes import HARDWARE_NODE
    from xytable_control.settings import CONTROLLER_NODE, TRAJECTORY_NODE
    from xytable_bringup.graph.run_params import write_param_files
    arg = context.launch_configurations
    hardware = arg['hardware']
    kind = hardware_kind(hardware)
    if kind.board and not arg['port']:
        raise RuntimeError(f'hardware:={hardware} needs port:=<board port> (an emulated board: '
                           f'use ./xytable run --hardware {hardware})')
    spec = RunSpec(scenario=arg['scenario'], cycles=int(arg['cycles']), clock_mode=arg['mode'],
                   sample_rate_hz=float(arg['sample_rate_hz']), seed=int(arg['seed']),
                   bag=arg['bag'] or None, sets=[s for s in arg['set'].split(';') if s.strip()],
                   hardware=hardware, port=arg['port'] or None,
                   compose=arg['compose'].lower() in ('true', '1', 'yes'), supervised=False,
                   rt_priority=int(arg['rt_priority']), cpu_latency_us=int(arg['cpu_latency_us']),
                   plant=arg['plant'])
    prep = prepare(spec)
    work = tempfile.mkdtemp(prefix='xytable-launch-')
    files = write_param_files(prep, work)
    port = [{'port': arg['port']}] if kind.board else []
    live = ([Node(package='xytable_bag', executable='live_node', output='screen',
                  parameters=[{'port': int(arg['live'])}])] if int(arg['live']) else [])
    if spec.compose:
        return live + [
            Node(package='xytable_bringup', executable='rig_container', output='screen',
                 additional_env=realtime_env(spec, 'rig'),
                 arguments=['--nodes', f'recorder,trajectory,controller,{hardware}'],
                 parameters=[files[RECORDER_NODE], files[TRAJECTORY_NODE],
                             files[CONTROLLER_NODE], files[HARDWARE_NODE], *port])]
    return live + [
        Node(package='xytable_bag', executable='recorder_node', output='screen',
             parameters=[files[RECORDER_NODE]]),
        Node(package='xytable_control', executable='trajectory_node', output='screen',
             parameters=[files[TRAJECTORY_NODE]]),
        Node(package='xytable_control', executable='controller_node', output='screen',
             additional_env=realtime_env(spec, 'controller'), parameters=[files[CONTROLLER_NODE]]),
        *_managed_hardware(kind.package, kind.executable, realtime_env(spec, HARDWARE_LABEL),
                           [files[HARDWARE_NODE], *port],
                           arg['autostart'].lower() in ('true', '1', 'yes')),
    ]


def generate_launch_description():
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=text)
         for name, (default, text) in ARGS.items()] + [OpaqueFunction(function=_nodes)])
