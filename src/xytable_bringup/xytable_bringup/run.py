"""``./xytable run``: one experiment through the real node graph, recorded to a bag.

Starts recorder, trajectory, controller and the hardware (the emulator, or the driver and an
emulated board) together as separate processes with parameter files; the hardware starts
sampling once the graph is connected. It follows the run, stops everything in order at the
end, on Ctrl-C or when a node dies, and prints the per-cycle tracking error and the bag's path.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import datetime
import os
import shutil
import signal
import sys
import tempfile
import time

import yaml
from xytable_bag.params import RECORDER_NODE, RECORDER_PARAMS
from xytable_contract import topics as T
from xytable_contract.codes import (DEFAULT_SAMPLE_RATE_HZ, HARDWARE_NODE, HARDWARE_STATUS,
                                    IDENTIFY_NODE, SAMPLE_RATE_MAX_HZ, SAMPLE_RATE_MIN_HZ)
from xytable_control.settings import (CONTROLLER_NODE, controller_config_from_params,
                                      controller_schema, default_controller_params,
                                      default_trajectory_params, TRAJECTORY_NODE,
                                      trajectory_params_from_params, trajectory_schema)
from xytable_control.trajectory import extent, start_position, total_samples

from xytable_bringup.graph import clean_shared_memory, Graph, NodeProcess
from xytable_bringup.scenarios import DEFAULT_SCENARIO, scenario_overrides

VERSION = '0.1.0'
SIM_NODE = HARDWARE_NODE
NODE_ALIASES = {'hw_sim': SIM_NODE, 'sim': SIM_NODE, SIM_NODE: SIM_NODE,
                'controller': CONTROLLER_NODE, CONTROLLER_NODE: CONTROLLER_NODE,
                'trajectory': TRAJECTORY_NODE, TRAJECTORY_NODE: TRAJECTORY_NODE,
                'recorder': RECORDER_NODE, RECORDER_NODE: RECORDER_NODE,
                'identify': IDENTIFY_NODE, IDENTIFY_NODE: IDENTIFY_NODE}
# The recorder's (and controller's) subscriptions the emulator waits for before sampling.
RECORDER_READY = {T.absolute(T.TRUTH_TOPIC): 1, T.absolute(T.CONTROLLER_STATE_TOPIC): 1,
                  T.absolute(T.SETPOINT_TOPIC): 2, T.absolute(T.REFERENCE_TOPIC): 2,
                  T.CLOCK_TOPIC: 1, T.DIAGNOSTICS_TOPIC: 2,
                  T.absolute(T.REFERENCE_REQUEST_TOPIC): 1}
EXIT_CONFIG = 2
EXIT_FAULT = 3
SOFT_LIMIT_MARGIN_M = 0.05      # soft travel limits: the trajectory's extent +- this [m]
# The processes of the sample loop: real-time scheduled in realtime mode (RunSpec.rt_priority).
RT_PROCESSES = ('emulator', 'controller', 'board', 'rig')
FINISH_WAIT_S = 15.0            # the hardware's bounded wait for the recorder at the end, + margin


class RunError(Exception):
    """The run could not be done; the message names the cause and the fix."""

    def __init__(self, message: str, code: int = EXIT_FAULT) -> None:
        super().__init__(message)
        self.code = code


@dataclass
class RunSpec:
    """What the user asked for."""

    scenario: str = DEFAULT_SCENARIO
    cycles: int = 4
    clock_mode: str = 'lockstep'
    sample_rate_hz: float = DEFAULT_SAMPLE_RATE_HZ
    seed: int = 1
    bag: str | None = None
    sets: list[str] = field(default_factory=list)
    domain_id: int | None = None
    ripple: bool = True
    quiet: bool = False
    inject: dict = field(default_factory=dict)   # fault injector parameters (delay_s, ...)
    hardware: str = 'emulator'                   # emulator (sim_node) | driver (driver_node)
    port: str | None = None                      # driver: board port; None = an emulated board
    board_args: list[str] = field(default_factory=list)   # extra emulated-board options
    stall_timeout_s: float = 10.0                # no hardware progress this long -> stop the run
    rt_priority: int = 50                        # realtime: SCHED_FIFO priority of hardware and
    #                                              controller (0: normal scheduling)
    compose: bool = False                        # all nodes in one process (rig_container)
    supervised: bool = True                      # ./xytable run's monitor subscribes to
    #                                              /diagnostics (False: a launch file)
    nominal: str | None = None                   # YAML of ./xytable identify: the controller's
    #                                              nominal model
    experiment: str = 'track'                    # track (trajectory + controller) | identify


def repo_root() -> str:
    """The repository root (XYTABLE_ROOT from ./xytable, else the working directory)."""
    return os.environ.get('XYTABLE_ROOT', os.getcwd())


def _sim_defaults() -> dict:
    """The emulator's schema defaults with its packaged hw_sim.yaml over them."""
    from xytable_control.settings import load_param_file
    from ament_index_python.packages import get_package_share_directory
    from xytable_contract.params import defaults
    from xytable_hw_sim.params import emulator_schema
    path = os.path.join(get_package_share_directory('xytable_hw_sim'), 'config', 'hw_sim.yaml')
    params = defaults(emulator_schema())
    params.update(load_param_file(path, SIM_NODE))
    return params


def hardware_schema(spec: 'RunSpec') -> list:
    """The typed schema of the run's hardware node (the emulator's, or the driver's)."""
    if spec.hardware == 'driver':
        from xytable_driver.params import driver_schema
        from xytable_hw_sim.params import EMULATOR_PARAMS
        return driver_schema() + EMULATOR_PARAMS   # the board takes the emulator's own
    from xytable_hw_sim.params import emulator_schema
    return emulator_schema()


def parse_sets(sets: list[str]) -> dict[str, dict]:
    """``node.param=value`` items -> {node name: {param: value}}; ValueError on bad keys."""
    out: dict[str, dict] = {}
    for item in sets:
        if '=' not in item or '.' not in item.split('=', 1)[0]:
            raise ValueError(f'--set {item!r}: expected node.param=value, e.g. '
                             'controller.adaptation.detune=2')
        key, raw = item.split('=', 1)
        node, param = key.split('.', 1)
        if node not in NODE_ALIASES:
            raise ValueError(f'--set {item!r}: unknown node {node!r}; known: hw_sim, controller, identify, '
                             'trajectory, recorder')
        try:
            value = yaml.safe_load(raw)
        except yaml.YAMLError:
            value = raw
        out.setdefault(NODE_ALIASES[node], {})[param] = value
    return out


@dataclass
class PreparedRun:
    """Merged, validated parameters of every node and where the run goes."""

    spec: RunSpec
    params: dict[str, dict]
    bag: str
    total_samples: int
    info: dict


def prepare(spec: RunSpec) -> PreparedRun:
    """Merge scenario, options and --set; validate every node's configuration in-process."""
    try:
        overrides = scenario_overrides(spec.scenario)
        sets = parse_sets(spec.sets)
    except ValueError as exc:
        raise RunError(str(exc), EXIT_CONFIG) from None
    check_spec(spec)
    if not 1 <= spec.cycles <= 1000:
        raise RunError(f'--cycles {spec.cycles}: allowed 1 .. 1000', EXIT_CONFIG)
    lockstep = spec.clock_mode == 'lockstep'
    ctl = default_controller_params()
    ctl.update(overrides)
    ctl.update(sample_rate_hz=spec.sample_rate_hz, reference_wait_s=5.0 if lockstep else 0.0,
               clock_mode=spec.clock_mode)
    trj = default_trajectory_params()
    trj.update(sample_rate_hz=spec.sample_rate_hz, cycles=spec.cycles)
    sim = hardware_params(spec, RECORDER_READY)
    # Composed, the recorder and the hardware share a process: what was published at the end
    # is in the recorder's queues at once, so neither needs to linger.
    linger = 0.1 if spec.compose else 0.5
    if spec.compose:
        sim['finish_linger_s'] = linger
    rec = recorder_params(spec, RUN_TOPICS, linger)
    schemas = {SIM_NODE: hardware_schema(spec), CONTROLLER_NODE: controller_schema(),
               TRAJECTORY_NODE: trajectory_schema(), RECORDER_NODE: RECORDER_PARAMS}
    try:
        sets = check_sets(sets, schemas, 'this run', './xytable identify')
        if spec.nominal:
            ctl.update(nominal_overrides(spec.nominal))
        ctl.update(sets.get(CONTROLLER_NODE, {}))
        trj.update(sets.get(TRAJECTORY_NODE, {}))
        sim.update(sets.get(SIM_NODE, {}))
        rec.update(sets.get(RECORDER_NODE, {}))
        if float(ctl['sample_rate_hz']) != float(trj['sample_rate_hz']) or \
                float(ctl['sample_rate_hz']) != float(sim['sample_rate_hz']):
            raise ValueError('sample_rate_hz differs between the nodes; use --sample-rate')
        traj = trajectory_params_from_params(trj)
        controller_config_from_params(ctl)
        validate_hardware(sim)
    except (ValueError, OSError, KeyError) as exc:
        raise RunError(f'configuration refused: {exc}', EXIT_CONFIG) from None
    dt = 1.0 / float(spec.sample_rate_hz)
    n = total_samples(traj, dt)
    lo, hi = extent(traj, dt)     # the controller's soft travel limits: the task + a margin
    given = sets.get(CONTROLLER_NODE, {})
    if 'safety.travel_min_m' not in given:
        ctl['safety.travel_min_m'] = [v - SOFT_LIMIT_MARGIN_M for v in lo]
    if 'safety.travel_max_m' not in given:
        ctl['safety.travel_max_m'] = [v + SOFT_LIMIT_MARGIN_M for v in hi]
    if 'initial_position_m' not in sets.get(SIM_NODE, {}):
        sim['initial_position_m'] = list(start_position(traj))
    bag = new_bag(spec, f'{spec.scenario}_s{spec.seed}')
    params = {SIM_NODE: sim, CONTROLLER_NODE: ctl, TRAJECTORY_NODE: trj, RECORDER_NODE: rec}
    info = {'scenario': spec.scenario, 'seed': spec.seed, 'clock_mode': spec.clock_mode,
            'sample_rate_hz': spec.sample_rate_hz, 'cycles': spec.cycles,
            'project_version': VERSION, 'sets': list(spec.sets), 'ripple': spec.ripple,
            'total_samples': n, 'hardware': spec.hardware, 'nominal_file': spec.nominal,
            'parameters': params}
    return PreparedRun(spec, params, bag, n, info)


# The topics a run's publishers put on the rig (relative names; the recorder waits for them).
RUN_TOPICS = (T.CLOCK_TOPIC, T.ENCODER_TOPIC, T.SETPOINT_TOPIC, T.TRUTH_TOPIC, T.REFERENCE_TOPIC,
              T.CONTROLLER_STATE_TOPIC)


def check_spec(spec: RunSpec) -> None:
    """The options every experiment shares (hardware, port, mode, rate, priority)."""
    if spec.hardware not in ('emulator', 'driver'):
        raise RunError(f'--hardware {spec.hardware!r}: allowed emulator | driver', EXIT_CONFIG)
    if spec.port and spec.hardware != 'driver':
        raise RunError('--port needs --hardware driver', EXIT_CONFIG)
    if spec.clock_mode not in ('lockstep', 'realtime'):
        raise RunError(f'--mode {spec.clock_mode!r}: allowed lockstep | realtime', EXIT_CONFIG)
    if not SAMPLE_RATE_MIN_HZ <= spec.sample_rate_hz <= SAMPLE_RATE_MAX_HZ:
        raise RunError(f'--sample-rate {spec.sample_rate_hz:g}: allowed {SAMPLE_RATE_MIN_HZ:g} .. '
                       f'{SAMPLE_RATE_MAX_HZ:g} Hz', EXIT_CONFIG)
    if not 0 <= spec.rt_priority <= 99:
        raise RunError(f'--rt-priority {spec.rt_priority}: allowed 0 (off) .. 99', EXIT_CONFIG)


def hardware_params(spec: RunSpec, ready: dict[str, int]) -> dict:
    """The emulator's (or driver's) parameters for a run; it starts sampling once the
    subscriptions in ``ready`` (topic -> count) are matched."""
    sim = _sim_defaults()
    sim.update(clock_mode=spec.clock_mode, sample_rate_hz=spec.sample_rate_hz, seed=spec.seed,
               ripple_enabled=spec.ripple, required_subscribers=2,
               wait_for_subscribers=[f'{t}={n - (t == T.DIAGNOSTICS_TOPIC and not spec.supervised)}'
                                     for t, n in ready.items()],
               recorder_lag_limit=400)      # realtime: only the recorder's readiness
    return sim


def recorder_params(spec: RunSpec, topics, linger: float) -> dict:
    """The recorder's parameters: ready once the publishers of ``topics`` (relative names;
    no /clock in realtime, no truth behind a driver) and both /diagnostics are matched."""
    lockstep = spec.clock_mode == 'lockstep'
    published = [T.absolute(t) for t in topics
                 if not (t == T.CLOCK_TOPIC and not lockstep)
                 and not (t == T.TRUTH_TOPIC and spec.hardware == 'driver')]
    published.append(f'{T.DIAGNOSTICS_TOPIC}=2')      # the hardware's and the controller's
    return {'flush_period_s': 0.25, 'linger_s': linger, 'compression': 'none',
            'poll_period_s': 0.01, 'log_time': 'clock' if lockstep else 'arrival',
            'wait_for_publishers': published}


def check_sets(sets: dict[str, dict], schemas: dict[str, list], what: str,
               elsewhere: str) -> dict[str, dict]:
    """Every --set names a node of this graph (else ``elsewhere`` has it), a parameter of its
    typed schema and a value the schema allows (the node's own message); ValueError otherwise.
    Returns the overrides as the nodes take them (an int given for a float made a float)."""
    from xytable_contract.params import check_overrides
    out = {}
    for node, given in sets.items():
        if node not in schemas:
            raise ValueError(f'--set: {node} is not part of {what}; it belongs to {elsewhere}')
        out[node] = check_overrides(node, schemas[node], given)
    return out


def new_bag(spec: RunSpec, name: str) -> str:
    """The bag directory of a run (``--bag`` or runs/<time>_<name>); refused if it exists."""
    stamp = datetime.datetime.now().strftime('%Y%m%d-%H%M%S')
    bag = spec.bag or os.path.join(repo_root(), 'runs', f'{stamp}_{name}')
    if os.path.exists(bag):
        raise RunError(f'--bag {bag} exists already; bags are never overwritten', EXIT_CONFIG)
    return bag


def nominal_overrides(path: str) -> dict:
    """The controller's ``nominal.<axis>.<key>`` parameters from a file of ./xytable identify
    (``nominal: {x: {...}, y: {...}}``; an axis it lacks keeps the packaged nominal)."""
    from xytable_control.friction_model import AxisNominal
    from xytable_control.settings import read_yaml
    try:
        data = read_yaml(path, '--nominal', '; write one with ./xytable identify --out FILE')
    except FileNotFoundError as exc:
        raise ValueError(str(exc)) from None
    block = data.get('nominal') if isinstance(data, dict) else None
    if not isinstance(block, dict) or not set(block) <= {'x', 'y'} or not block:
        raise ValueError(f'--nominal {path}: needs a mapping "nominal:" with x: and/or y: '
                         '(as ./xytable identify writes it)')
    fields = set(AxisNominal.__dataclass_fields__)
    out = {}
    for axis, values in block.items():
        if not isinstance(values, dict) or set(values) != fields:
            raise ValueError(f'--nominal {path}: nominal.{axis} needs exactly '
                             f'{", ".join(sorted(fields))}')
        for key, value in values.items():
            if not isinstance(value, (int, float)) or value != value:
                raise ValueError(f'--nominal {path}: nominal.{axis}.{key} = {value!r} is not '
                                 'a number')
            out[f'nominal.{axis}.{key}'] = float(value)
    return out


def validate_hardware(sim: dict) -> None:
    """The emulator's checks across its parameters (its schema's, xytable_hw_sim.params)."""
    from xytable_hw_sim.params import validate
    validate(sim)


class _ParamDumper(yaml.SafeDumper):
    """Quotes the strings that ROS' parameter parser reads as booleans (YAML 1.1: y, n,
    on, off, ...), which PyYAML writes bare: axes: y would reach a node as True."""


_BOOLISH = {'y', 'n', 'yes', 'no', 'on', 'off', 'true', 'false'}
_ParamDumper.add_representer(str, lambda d, v: d.represent_scalar(
    'tag:yaml.org,2002:str', v, style="'" if v.lower() in _BOOLISH else None))


def _write_params(folder: str, node: str, params: dict) -> str:
    path = os.path.join(folder, f'{node}.yaml')
    with open(path, 'w', encoding='utf-8') as fh:
        yaml.dump({node: {'ros__parameters': params}}, fh, Dumper=_ParamDumper, sort_keys=True)
    return path


def write_param_files(prep: PreparedRun, folder: str) -> dict[str, str]:
    """Every node's parameter file (and the run description the recorder stores in the
    bag) in ``folder``; {node name: path}. Used by ./xytable run and the launch file."""
    info_path = os.path.join(folder, 'run_info.yaml')
    with open(info_path, 'w', encoding='utf-8') as fh:
        yaml.safe_dump(prep.info, fh, sort_keys=False)
    params = dict(prep.params)
    params[RECORDER_NODE] = dict(params[RECORDER_NODE], bag_path=os.path.abspath(prep.bag),
                                 run_info_file=info_path)
    return {node: _write_params(folder, node, p) for node, p in params.items()}


class _Monitor:
    """An in-process rclpy node that watches /diagnostics and the graph for the supervisor."""

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from xytable_common import contract
        self._rclpy = rclpy
        self.context = rclpy.Context()
        from rclpy.signals import SignalHandlerOptions
        # The supervisor handles SIGINT itself (to stop the nodes in order).
        rclpy.init(context=self.context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('xytable_run_monitor', context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.last: dict[str, dict] = {}
        self.node.create_subscription(DiagnosticArray, contract.DIAGNOSTICS_TOPIC, self._on_diag,
                                      contract.DIAGNOSTICS_QOS)

    def _on_diag(self, msg) -> None:
        for st in msg.status:
            values = {kv.key: kv.value for kv in st.values}
            values['_message'] = st.message
            values['_level'] = st.level[0] if isinstance(st.level, (bytes, bytearray)) else st.level
            self.last[st.name] = values

    def spin(self, seconds: float) -> None:
        """Process callbacks for about this long."""
        end = time.monotonic() + seconds
        while True:
            left = end - time.monotonic()
            if left <= 0:
                break
            self.executor.spin_once(timeout_sec=min(left, 0.05))

    def subscribers(self, topic: str) -> int:
        """Subscriptions on a topic in the graph."""
        return self.node.count_subscribers(topic)

    def close(self) -> None:
        """Destroy the node and the context."""
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.shutdown(context=self.context)


def _domain(spec: RunSpec) -> int:
    if spec.domain_id is not None:
        return spec.domain_id
    env = os.environ.get('ROS_DOMAIN_ID', '')
    return int(env) if env.isdigit() else 0


def execute(prep: PreparedRun, out=sys.stdout) -> int:
    """Run the prepared graph; return the exit code (0 = the run completed)."""
    spec = prep.spec
    domain = _domain(spec)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain),
               ROS_AUTOMATIC_DISCOVERY_RANGE=os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST'),
               PYTHONUNBUFFERED='1', RCUTILS_COLORIZED_OUTPUT='0')
    os.makedirs(os.path.dirname(os.path.abspath(prep.bag)), exist_ok=True)
    work = tempfile.mkdtemp(prefix='xytable-run-')
    files = write_param_files(prep, work)
    say = (lambda *a: None) if spec.quiet else (lambda msg: print(msg, file=out, flush=True))
    graph = Graph()
    interrupted = {'flag': False}

    def on_signal(signum, _frame):
        interrupted['flag'] = True
    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}

    def node(label, pkg, exe, node_name, extra=()):
        return graph.add(NodeProcess(label, pkg, exe,
                                     ['--params-file', files[node_name], *extra],
                                     os.path.join(work, f'{label}.log'), node_env(label)))

    def node_env(label):
        """Realtime: the sample loop's processes get SCHED_FIFO."""
        out = dict(env)
        if spec.clock_mode == 'realtime' and label in RT_PROCESSES:
            # SingleThreadedExecutor unless XYTABLE_EXECUTOR=events: the EventsExecutor halves
            # the per-message cost, but with it the emulator once went 55 ms without taking a
            # setpoint at 200 Hz and the watchdog tripped (1 run in 5; see BENCHMARKS.md).
            if spec.rt_priority:
                out['XYTABLE_RT_PRIORITY'] = str(spec.rt_priority)
        return out
    monitor = None
    code = 0
    message = ''
    try:
        what = (f'identify {prep.info.get("axes")}: {prep.total_samples} samples'
                if spec.experiment == 'identify' else f'run {spec.scenario}: {spec.cycles} cycles')
        say(f'[xytable] {what}, {spec.clock_mode}, {spec.sample_rate_hz:g} Hz, seed {spec.seed}, '
            f'ROS domain {domain}')
        if spec.compose:
            _start_composed(graph, spec, prep, files, work, node_env('rig'))
        else:
            _start_processes(node, graph, spec, prep, work, env, node_env)
        monitor = _Monitor(domain)
        code, message = _supervise(graph, monitor, prep, interrupted, say)
    except RunError as exc:
        code, message = exc.code, str(exc)
    finally:
        # The recorder last, and given time: it writes what is queued and closes the bag
        # (metadata.yaml); only a recorder that does not end in 30 s is killed.
        # (composed: the rig stops its nodes in that order itself)
        _await_recorder(graph)
        graph.stop(order=['rig'], grace_s=30.0, kill_rest=False)
        graph.stop(order=['emulator', 'board', 'controller', 'injector', 'trajectory'],
                   kill_rest=False)
        graph.stop(order=['recorder'], grace_s=30.0)
        if monitor is not None:
            monitor.close()
        for s, h in old.items():
            signal.signal(s, h)
        if any(n.returncode is not None and n.returncode < 0 for n in graph.nodes):
            clean_shared_memory(env)
        _keep_run_files(prep.bag, work, graph)
    if message:
        print(f'[xytable] {message}', file=sys.stderr, flush=True)
    return code


RECORDER_UP = 'recording '      # the recorder's log line once its bag is open


def _await_recorder(graph: Graph, timeout_s: float = 20.0) -> None:
    """A recorder still starting up (a node died in the first second) is given time to open
    its bag, so that the SIGINT that stops it closes a bag instead of ending a process that has
    not yet installed its signal handling (the run then left no bag at all)."""
    rec = graph.get('recorder') or graph.get('rig')
    if rec is None:
        return
    deadline = time.monotonic() + timeout_s
    while rec.returncode is None and time.monotonic() < deadline \
            and RECORDER_UP not in rec.log_tail(400):
        time.sleep(0.05)


def _start_processes(node, graph: Graph, spec: RunSpec, prep: PreparedRun, work: str,
                     env: dict, node_env) -> None:
    """The graph as one process per node."""
    node('recorder', 'xytable_bag', 'recorder_node', RECORDER_NODE)
    if spec.experiment == 'identify':         # the identification node in the controller's place
        from xytable_contract.codes import IDENTIFY_NODE
        node('controller', 'xytable_control', 'identify_node', IDENTIFY_NODE)
    else:
        node('trajectory', 'xytable_control', 'trajectory_node', TRAJECTORY_NODE)
        remap = []
        if spec.inject:
            _start_injector(graph, spec, work, env)
            remap = ['-r', 'table/setpoint:=table/setpoint_raw']
        node('controller', 'xytable_control', 'controller_node', CONTROLLER_NODE, remap)
    # All nodes start together: a DDS participant that joins later is discovered only at
    # the others' next periodic announcement (~3 s). The emulator waits for the graph.
    if spec.hardware == 'emulator':
        node('emulator', 'xytable_hw_sim', 'sim_node', SIM_NODE)
    else:
        port = spec.port or _start_board(graph, prep, work, node_env('board'))
        node('emulator', 'xytable_driver', 'driver_node', SIM_NODE, ['-p', f'port:={port}'])


def _start_injector(graph: Graph, spec: RunSpec, work: str, env: dict) -> None:
    graph.add(NodeProcess('injector', 'xytable_bringup', 'fault_injector',
                          [arg for k, v in spec.inject.items() for arg in ('-p', f'{k}:={v}')],
                          os.path.join(work, 'injector.log'), env))


def _start_composed(graph: Graph, spec: RunSpec, prep: PreparedRun, files: dict,
                    work: str, env: dict) -> None:
    """The graph's nodes in one process (rig_container), labelled 'rig'; the emulated board
    and the fault injector stay processes of their own (they are not ROS nodes of the rig)."""
    hardware = 'emulator' if spec.hardware == 'emulator' else 'driver'
    args = ['--nodes', f'recorder,trajectory,controller,{hardware}', '--ros-args']
    for name in (RECORDER_NODE, TRAJECTORY_NODE, CONTROLLER_NODE, SIM_NODE):
        args += ['--params-file', files[name]]
    # node-scoped parameters and remaps: in one process a plain -p or -r reaches every node
    if spec.inject:
        _start_injector(graph, spec, work, env)
        args += ['-r', f'{CONTROLLER_NODE}:table/setpoint:=table/setpoint_raw']
    if spec.hardware == 'driver':
        port = spec.port or _start_board(graph, prep, work, env)
        args += ['-p', f'{SIM_NODE}:port:={port}']
    graph.add(NodeProcess('rig', 'xytable_bringup', 'rig_container', args,
                          os.path.join(work, 'rig.log'), env, plain=True))


def _start_board(graph: Graph, prep: PreparedRun, work: str, env: dict) -> str:
    """Start an emulated board on a pseudo-terminal; return the pty path it prints."""
    sim = prep.params[SIM_NODE]
    args = ['--transport', 'pty', '--sample-rate-hz', f'{float(sim["sample_rate_hz"]):g}',
            '--seed', str(sim['seed']), '--lockstep-timeout-s', str(sim['lockstep_timeout_s']),
            '--initial-position', *[repr(float(v)) for v in sim['initial_position_m']],
            '--travel-limits', *[repr(float(v)) for v in sim['travel_limits_m']]]
    if not sim['ripple_enabled']:
        args.append('--no-ripple')
    board = graph.add(NodeProcess('board', 'xytable_hw_sim', 'emulated_board',
                                  args + list(prep.spec.board_args),
                                  os.path.join(work, 'board.log'), env, plain=True))
    deadline = time.monotonic() + 20.0
    while time.monotonic() < deadline:
        first = board.log_tail(200).splitlines()[:1]
        if first and first[0].startswith('/'):
            return first[0].strip()
        if board.returncode is not None:
            raise RunError(f'emulated board stopped ({board.describe_exit()}):\n{board.log_tail()}')
        time.sleep(0.02)
    raise RunError('emulated board did not report its pty within 20 s')


def _keep_run_files(bag: str, work: str, graph: Graph) -> None:
    """Copy parameter files, node logs and CPU times into <bag>/xytable/ (or next to it)."""
    dest = os.path.join(bag, 'xytable') if os.path.isdir(bag) else bag + '.xytable'
    os.makedirs(dest, exist_ok=True)
    with open(os.path.join(work, 'cpu.yaml'), 'w', encoding='utf-8') as fh:
        yaml.safe_dump({n.label: round(n.cpu_s, 3) for n in graph.nodes}, fh)
    for name in os.listdir(work):
        shutil.copy2(os.path.join(work, name), os.path.join(dest, name))
    shutil.rmtree(work, ignore_errors=True)


def _check_alive(graph: Graph, labels: list[str]) -> None:
    for label in labels:
        n = graph.get(label)
        if n is not None and n.returncode is not None and n.returncode != 0:
            code = EXIT_CONFIG if n.returncode == EXIT_CONFIG else EXIT_FAULT
            raise RunError(f'{label} node stopped before the run ({n.describe_exit()}):\n'
                           f'{n.log_tail()}', code)


def _emulator_started(graph: Graph, monitor: _Monitor) -> bool:
    """Has the emulator begun sampling? (its diagnostics, or its log if they are not seen yet)"""
    hw = monitor.last.get(HARDWARE_STATUS, {})
    if hw and hw.get('_message') != 'waiting for the graph':
        return True
    return 'sampling started' in _hardware_process(graph).log_tail(40)


def _hardware_process(graph: Graph) -> NodeProcess:
    """The process of the hardware side: the emulator or driver, or the composed rig."""
    return graph.get('emulator') or graph.get('rig')


def _supervise(graph: Graph, monitor: _Monitor, prep: PreparedRun, interrupted: dict, say) -> tuple[int, str]:
    """Follow the run to its end, a node's death or Ctrl-C."""
    total = prep.total_samples
    last_print = 0.0
    t0 = time.monotonic()
    started = False
    last_sample, last_progress = None, t0
    while True:
        monitor.spin(0.1)
        now = time.monotonic()
        if not started:
            # Before sampling starts a node that stops is a start-up failure (e.g. refused
            # configuration); the emulator gives up by itself after start_timeout_s.
            if interrupted['flag']:
                return 130, 'interrupted before the run started'
            _check_alive(graph, ['recorder', 'trajectory', 'controller', 'injector', 'emulator',
                                 'rig'])
            started = _emulator_started(graph, monitor)
        hw = monitor.last.get(HARDWARE_STATUS, {})
        if now - last_print > 0.5:
            for n in graph.nodes:
                n.sample_cpu()
        if now - last_print > 1.0 and hw:
            k = int(hw.get('sample', 0))
            say(f'[xytable] sample {k}/{total} ({100.0 * k / max(total, 1):.0f} %), '
                f'{hw.get("_message", "")}, late {hw.get("late")}, missing {hw.get("missing")}, '
                f'saturated {hw.get("saturated")}, {now - t0:.1f} s')
            last_print = now
        if interrupted['flag']:
            return 130, 'interrupted (Ctrl-C): nodes stopped, bag closed'
        sample = hw.get('sample')
        if sample != last_sample:
            last_sample, last_progress = sample, now
        elif sample is not None and started and now - last_progress > prep.spec.stall_timeout_s + (
                # a finished hardware waits (bounded, <= 10 s) for the recorder to report the
                # last sample before it exits: that is its end, not a stall
                FINISH_WAIT_S if hw.get('_message') == 'finished' else 0.0):
            # (only once the hardware's diagnostics are heard: a monitor that has not yet
            # discovered the emulator must not mistake that for a stall)
            ctl = monitor.last.get('xytable_controller', {})
            return EXIT_FAULT, (f'no progress for {prep.spec.stall_timeout_s:g} s at sample '
                                f'{sample}: hardware: {hw.get("_message")}; controller: '
                                f'{ctl.get("_message")}; stopped the run')
        emu = _hardware_process(graph)
        if emu.returncode is not None:
            if emu.returncode != 0:
                # Give the controller time to notice the silence and report it (recorded).
                timeout = float(prep.params.get(CONTROLLER_NODE, {}).get('hardware_timeout_s', 1.0))
                deadline = time.monotonic() + timeout + 3.0
                ctl = {}
                while time.monotonic() < deadline:
                    monitor.spin(0.1)
                    ctl = monitor.last.get('xytable_controller', {})
                    if str(ctl.get('_message', '')).startswith('hardware silent'):
                        monitor.spin(0.3)     # let the recorder take the report too
                        break
                return EXIT_FAULT, (f'{emu.label} stopped ({emu.describe_exit()}) before the end of '
                                    f'the run; controller: {ctl.get("_message", "?")}.\n'
                                    f'{emu.log_tail()}')
            # The others finish by themselves on the FINISHED sample; one that missed it (a
            # loaded machine) is stopped with SIGINT, which is an orderly end too.
            graph.wait_all(['controller', 'trajectory'], timeout_s=5.0)
            graph.wait_all(['recorder'], timeout_s=60.0)    # it ends once its backlog is written
            graph.stop(order=['board', 'controller', 'injector', 'trajectory', 'recorder'], grace_s=15.0)
            bad = [n for n in graph.nodes if n.returncode not in (0, None)]
            if bad:
                return EXIT_FAULT, '; '.join(f'{n.label}: {n.describe_exit()}' for n in bad)
            return 0, ''
        for label in ('controller', 'trajectory', 'recorder', 'injector'):
            n = graph.get(label)
            if n is None:
                continue
            if n.returncode == 0:
                continue   # a node exits 0 only once it saw the end of the run
            if n.returncode is not None:
                # Let the hardware's watchdog trip and record a second of the coast-down at
                # zero current. The trip comes when the hardware notices the silence, which
                # can be later than the death (e.g. while it waited for a slow recorder), so
                # wait for the fault itself, bounded.
                timeout = float(prep.params[SIM_NODE].get('lockstep_timeout_s', 2.0))
                deadline = time.monotonic() + timeout + 10.0
                while time.monotonic() < deadline and _hardware_process(graph).returncode is None:
                    monitor.spin(0.1)
                    if monitor.last.get(HARDWARE_STATUS, {}).get('fault') == 'True':
                        monitor.spin(1.0)
                        break
                hw = monitor.last.get(HARDWARE_STATUS, {})
                return EXIT_FAULT, (f'{label} node died ({n.describe_exit()}) at sample '
                                    f'{hw.get("sample")}; emulator: {hw.get("_message")}.\n'
                                    f'{n.log_tail()}')


def hardware_fault(run) -> str:
    """What tripped during a run ('' if nothing), from the bag's diagnostics: the controller's
    safety trip (following error, soft travel limit) and the fault the hardware latched."""
    hw = next((v for k, v in run.diagnostics.items() if k.startswith('xytable_hw')), {})
    trip = run.diagnostics.get('xytable_controller', {}).get('safety_trip', '')
    faults = str(hw.get('faults', '0'))
    parts = [f'controller safety trip, {trip}'] if trip else []
    faulted = run.encoder_sample[run.encoder_status == 1]      # EncoderSample.STATUS_FAULT
    if (faults.isdigit() and int(faults) > 0) or hw.get('fault') == 'True':
        message = hw.get('_message', '')
        parts.append('hardware: ' + (hw.get('fault_reason') or (
            message if message.startswith('FAULT') else
            'a latched fault (the hardware gave no reason; a board reports counts only)')))
    elif len(faulted):   # the encoder stream says so even where no diagnostics were recorded
        parts.append(f'hardware: encoder samples report a latched FAULT from sample '
                     f'{int(faulted.min())} on')
    return '; '.join(parts)


def print_result(prep: PreparedRun, out=sys.stdout) -> str:
    """Per-cycle table and the bag's path; returns the hardware's latched fault ('' if none)."""
    from xytable_analysis.bag_io import load_run
    from xytable_analysis.metrics import cycles_from_encoder, cycles_from_truth
    from xytable_analysis.report import cycle_table
    run = load_run(prep.bag)
    print(cycle_table(cycles_from_encoder(run), 'tracking error (encoder), per cycle:'), file=out)
    truth = cycles_from_truth(run)
    if truth:
        print(cycle_table(truth, 'true tracking error (emulator truth), per cycle:'), file=out)
    print(f'bag: {prep.bag}', file=out, flush=True)
    return hardware_fault(run)
