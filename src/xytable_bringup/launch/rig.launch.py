"""The rig's node graph for ``ros2 launch xytable_bringup rig.launch.py`` (a full ROS install).

The same run as ``./xytable run``: the parameters come from the same ``prepare()`` (scenario,
sample rate, cycles, ``set:=`` overrides), written to parameter files, and the same
executables. The run ends through the hardware contract: the controller tells the hardware
the run's length on ``table/run_end``. Arguments::

    scenario:=full-unknown-adaptive  cycles:=4  mode:=lockstep|realtime  sample_rate_hz:=200  seed:=1
    bag:=runs/<name>  hardware:=emulator|driver  port:=/dev/ttyUSB0 (driver)
    plant:=appendix|rig     (the emulated table: the paper's model, or the real rig's dynamics)
    compose:=false|true     (true: every node in one process, rig_container)
    rt_priority:=50  cpu_latency_us:=0   (realtime: the sample loop's scheduling, as ./xytable run)
    set:="controller.mode=pd;hw_sim.ripple_enabled=false"
    live:=8765              (a live view: Foxglove WebSocket server on that port; 0: none)

Every node exits by itself at the end of the run (the recorder last, once it closed the bag),
and launch ends with them. Ctrl-C stops them; the hardware goes to zero current.
"""
import tempfile

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch_ros.actions import Node
from xytable_bringup.scenarios import default_scenario, load_scenarios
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
    'hardware': ('emulator', 'emulator | driver'),
    'plant': ('appendix', 'the emulated table: appendix (the paper\'s model) | rig (the real '
              'rig\'s dynamics, xytable_hw_sim/config/plants/rig.yaml)'),
    'port': ('', 'driver: the board port (required with hardware:=driver)'),
    'compose': ('false', 'true: all nodes in one process (rig_container)'),
    'rt_priority': ('50', 'realtime: SCHED_FIFO priority of hardware and controller (0: off)'),
    'cpu_latency_us': ('0', 'realtime: CPU wake-up latency bound held while they run [us] '
                       '(-1: leave idling to the OS)'),
    'set': ('', 'NODE.PARAM=VALUE overrides, separated by ";"'),
    'live': ('0', 'Foxglove WebSocket port of a live view of the run (0: none)'),
}


def _nodes(context):
    from xytable_bringup.run import (CONTROLLER_NODE, prepare, realtime_env, RECORDER_NODE,
                                     RunSpec, SIM_NODE, TRAJECTORY_NODE)
    from xytable_bringup.run_params import write_param_files
    arg = context.launch_configurations
    hardware = arg['hardware']
    if hardware == 'driver' and not arg['port']:
        raise RuntimeError('hardware:=driver needs port:=<board port> (an emulated board: use '
                           './xytable run --hardware driver)')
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
    hw_pkg, hw_exe = (('xytable_hw_sim', 'sim_node') if hardware == 'emulator'
                      else ('xytable_driver', 'driver_node'))
    port = [{'port': arg['port']}] if hardware == 'driver' else []
    live = ([Node(package='xytable_bag', executable='live_node', output='screen',
                  parameters=[{'port': int(arg['live'])}])] if int(arg['live']) else [])
    if spec.compose:
        return live + [
            Node(package='xytable_bringup', executable='rig_container', output='screen',
                 additional_env=realtime_env(spec, 'rig'),
                 arguments=['--nodes', f'recorder,trajectory,controller,{hardware}'],
                 parameters=[files[RECORDER_NODE], files[TRAJECTORY_NODE],
                             files[CONTROLLER_NODE], files[SIM_NODE], *port])]
    return live + [
        Node(package='xytable_bag', executable='recorder_node', output='screen',
             parameters=[files[RECORDER_NODE]]),
        Node(package='xytable_control', executable='trajectory_node', output='screen',
             parameters=[files[TRAJECTORY_NODE]]),
        Node(package='xytable_control', executable='controller_node', output='screen',
             additional_env=realtime_env(spec, 'controller'), parameters=[files[CONTROLLER_NODE]]),
        Node(package=hw_pkg, executable=hw_exe, output='screen',
             additional_env=realtime_env(spec, 'emulator'), parameters=[files[SIM_NODE], *port]),
    ]


def generate_launch_description():
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=text)
         for name, (default, text) in ARGS.items()] + [OpaqueFunction(function=_nodes)])
