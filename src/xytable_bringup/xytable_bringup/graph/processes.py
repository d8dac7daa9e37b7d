"""The processes of a run: each node with its parameter file and log (or all composed in one
rig_container), the emulated board on a pty, the fault injector; their environment (SCHED_FIFO
for the sample loop in realtime); the orderly stop (the recorder last); and the run's files
kept beside the bag."""
from __future__ import annotations

import os
import shutil
import tempfile
import time

import yaml

from xytable_bringup.graph.nodes import clean_shared_memory, Graph, NodeProcess, sampling_cpu
from xytable_bringup.graph.hardware_kinds import HARDWARE_LABEL, hardware_kind
from xytable_bringup.graph.run import PreparedRun, realtime_env, RunError, RunSpec
from xytable_bag.params import RECORDER_NODE
from xytable_contract.codes import HARDWARE_NODE
from xytable_control.settings import CONTROLLER_NODE, TRAJECTORY_NODE
from xytable_bringup.graph.run_params import write_param_files


def _domain(spec: RunSpec) -> int:
    if spec.domain_id is not None:
        return spec.domain_id
    env = os.environ.get('ROS_DOMAIN_ID', '')
    return int(env) if env.isdigit() else 0


class Launch:
    """The run's processes: their environment, parameter files, logs, start and stop."""

    def __init__(self, prep: PreparedRun) -> None:
        self.prep, self.spec = prep, prep.spec
        self.domain = _domain(self.spec)
        self.env = dict(os.environ, ROS_DOMAIN_ID=str(self.domain),
                        ROS_AUTOMATIC_DISCOVERY_RANGE=os.environ.get(
                            'ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST'),
                        PYTHONUNBUFFERED='1', RCUTILS_COLORIZED_OUTPUT='0')
        os.makedirs(os.path.dirname(os.path.abspath(prep.bag)), exist_ok=True)
        self.work = tempfile.mkdtemp(prefix='xytable-run-')
        self.files = write_param_files(prep, self.work)
        self.graph = Graph()

    def node(self, label, pkg, exe, node_name, extra=()):
        """Start one node process with its parameter file."""
        return self.graph.add(NodeProcess(label, pkg, exe,
                                          ['--params-file', self.files[node_name], *extra],
                                          os.path.join(self.work, f'{label}.log'),
                                          self.node_env(label)))

    def node_env(self, label: str) -> dict:
        """Realtime: the sample loop's processes get SCHED_FIFO, and hold the CPUs' wake-up
        latency bound while they run."""
        return dict(self.env, **realtime_env(self.spec, label))

    def start(self) -> None:
        if self.spec.live_port:        # first: it is a subscriber the run does not wait for
            self.graph.add(NodeProcess('live', 'xytable_bag', 'live_node',
                                       ['-p', f'port:={self.spec.live_port}'],
                                       os.path.join(self.work, 'live.log'), self.env))
        if self.spec.compose:
            _start_composed(self.graph, self.spec, self.prep, self.files, self.work,
                            self.node_env('rig'))
        else:
            _start_processes(self.node, self.graph, self.spec, self.prep, self.work, self.env,
                             self.node_env)

    def stop(self) -> None:
        """The recorder last, and given time: it writes what is queued and closes the bag
        (metadata.yaml); only a recorder that does not end in 30 s is killed (composed: the
        rig stops its nodes in that order itself)."""
        graph = self.graph
        await_recorder(graph)
        graph.stop(order=['rig'], grace_s=30.0, kill_rest=False)
        graph.stop(order=[HARDWARE_LABEL, 'board', 'controller', 'injector', 'trajectory', 'live'],
                   kill_rest=False)
        graph.stop(order=['recorder'], grace_s=30.0)
        if any(n.returncode is not None and n.returncode < 0 for n in graph.nodes):
            clean_shared_memory(self.env)

    def keep_files(self) -> None:
        _keep_run_files(self.prep.bag, self.work, self.graph)


RECORDER_UP = 'recording '      # the recorder's log line once its bag is open


def await_recorder(graph: Graph, timeout_s: float = 20.0) -> None:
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
    elif spec.experiment == 'frf':            # the frequency-response experiment, likewise
        from xytable_contract.codes import FRF_NODE
        node('controller', 'xytable_control', 'frf_node', FRF_NODE)
    else:
        node('trajectory', 'xytable_control', 'trajectory_node', TRAJECTORY_NODE)
        remap = []
        if spec.inject:
            _start_injector(graph, spec, work, env)
            remap = ['-r', 'table/setpoint:=table/setpoint_raw']
        node('controller', 'xytable_control', 'controller_node', CONTROLLER_NODE, remap)
    # All nodes start together: a DDS participant that joins later is discovered only at
    # the others' next periodic announcement (~3 s). The hardware waits for the graph.
    kind = hardware_kind(spec.hardware)
    extra = []
    if kind.board:
        extra = ['-p', f'port:={spec.port or _start_board(graph, prep, work, node_env("board"))}']
    node(HARDWARE_LABEL, kind.package, kind.executable, HARDWARE_NODE, extra)


def _start_injector(graph: Graph, spec: RunSpec, work: str, env: dict) -> None:
    graph.add(NodeProcess('injector', 'xytable_bringup', 'fault_injector',
                          [arg for k, v in spec.inject.items() for arg in ('-p', f'{k}:={v}')],
                          os.path.join(work, 'injector.log'), env))


def _start_composed(graph: Graph, spec: RunSpec, prep: PreparedRun, files: dict,
                    work: str, env: dict) -> None:
    """The graph's nodes in one process (rig_container), labelled 'rig'; the emulated board
    and the fault injector stay processes of their own (they are not ROS nodes of the rig)."""
    kind = hardware_kind(spec.hardware)
    args = ['--nodes', f'recorder,trajectory,controller,{kind.name}', '--ros-args']
    for name in (RECORDER_NODE, TRAJECTORY_NODE, CONTROLLER_NODE, HARDWARE_NODE):
        args += ['--params-file', files[name]]
    # node-scoped parameters and remaps: in one process a plain -p or -r reaches every node
    if spec.inject:
        _start_injector(graph, spec, work, env)
        args += ['-r', f'{CONTROLLER_NODE}:table/setpoint:=table/setpoint_raw']
    if kind.board:
        port = spec.port or _start_board(graph, prep, work, env)
        args += ['-p', f'{HARDWARE_NODE}:port:={port}']
    graph.add(NodeProcess('rig', 'xytable_bringup', 'rig_container', args,
                          os.path.join(work, 'rig.log'), env, plain=True))


def _start_board(graph: Graph, prep: PreparedRun, work: str, env: dict) -> str:
    """Start an emulated board on a pseudo-terminal; return the pty path it prints."""
    sim = prep.params[HARDWARE_NODE]
    args = ['--transport', 'pty', '--sample-rate-hz', f'{float(sim["sample_rate_hz"]):g}',
            '--seed', str(sim['seed']), '--lockstep-timeout-s', str(sim['lockstep_timeout_s']),
            '--initial-position', *[repr(float(v)) for v in sim['initial_position_m']],
            '--travel-limits', *[repr(float(v)) for v in sim['travel_limits_m']]]
    if not sim['ripple_enabled']:
        args.append('--no-ripple')
    # the plant behind the wire is the emulator's: Table 2 overrides and the rig's effects
    args += ['--params-file', os.path.join(work, f'{HARDWARE_NODE}.yaml')]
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
        yaml.safe_dump({'lifetime_s': {n.label: round(n.cpu_s, 3) for n in graph.nodes},
                        'sampling': sampling_cpu(graph.nodes)}, fh)
    for name in os.listdir(work):
        shutil.copy2(os.path.join(work, name), os.path.join(dest, name))
    shutil.rmtree(work, ignore_errors=True)
