"""``./xytable run``: what one experiment is (:class:`RunSpec`) and every node's merged,
validated parameters for it (:func:`prepare`). :mod:`xytable_bringup.graph.supervisor` then runs it
through the real node graph, recorded to a bag; :mod:`xytable_bringup.graph.run_params` holds the
parameter plumbing (``--set``, schemas, parameter files).
"""
from __future__ import annotations

from dataclasses import dataclass, field
import datetime
import os

from xytable_bag.params import RECORDER_NODE, RECORDER_PARAMS
from xytable_contract import topics as T
from xytable_contract.codes import DEFAULT_SAMPLE_RATE_HZ
from xytable_contract.params import sample_period_s, sample_rate_refusal
from xytable_control.schemas import controller_schema, trajectory_schema
from xytable_control.settings import (CONTROLLER_NODE, controller_config_from_params,
                                      default_controller_params, default_trajectory_params,
                                      TRAJECTORY_NODE, trajectory_params_from_params)
from xytable_control.trajectory import extent, start_position, total_samples

from xytable_bringup.graph.hardware_kinds import (board_kinds, DEFAULT as DEFAULT_HARDWARE,
                                            HARDWARE_LABEL, hardware_kind)
from xytable_bringup.graph.run_params import (check_sets, hardware_defaults, hardware_schema,
                                        nominal_overrides, parse_sets, validate_hardware)
from xytable_contract.codes import HARDWARE_NODE
from xytable_bringup.graph.scenarios import default_scenario, scenario_overrides

VERSION = '0.1.0'
# The recorder's (and controller's) subscriptions the hardware waits for before sampling.
RECORDER_READY = {T.absolute(T.TRUTH_TOPIC): 1, T.absolute(T.CONTROLLER_STATE_TOPIC): 1,
                  T.absolute(T.SETPOINT_TOPIC): 2, T.absolute(T.REFERENCE_TOPIC): 2,
                  T.CLOCK_TOPIC: 1, T.DIAGNOSTICS_TOPIC: 2,
                  T.absolute(T.REFERENCE_REQUEST_TOPIC): 1}
EXIT_CONFIG = 2
EXIT_FAULT = 3
SOFT_LIMIT_MARGIN_M = 0.05      # soft travel limits: the trajectory's extent +- this [m]
# The processes of the sample loop: real-time scheduled in realtime mode (RunSpec.rt_priority).
RT_PROCESSES = (HARDWARE_LABEL, 'controller', 'board', 'rig')
FINISH_WAIT_S = 15.0            # the hardware's bounded wait for the recorder at the end, + margin


class RunError(Exception):
    """The run could not be done; the message names the cause and the fix."""

    def __init__(self, message: str, code: int = EXIT_FAULT) -> None:
        super().__init__(message)
        self.code = code


@dataclass
class RunSpec:
    """What the user asked for."""

    scenario: str = field(default_factory=default_scenario)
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
    hardware: str = DEFAULT_HARDWARE             # a kind of xytable_bringup.graph.hardware_kinds
    port: str | None = None                      # a board kind's port; None = an emulated board
    board_args: list[str] = field(default_factory=list)   # extra emulated-board options
    stall_timeout_s: float = 10.0                # no hardware progress this long -> stop the run
    rt_priority: int = 50                        # realtime: SCHED_FIFO priority of hardware and
    #                                              controller (0: normal scheduling)
    cpu_latency_us: int = 0                      # realtime: PM QoS wake-up latency bound of the
    #                                              CPUs while the sample loop runs (-1: none)
    compose: bool = False                        # all nodes in one process (rig_container)
    supervised: bool = True                      # ./xytable run's monitor subscribes to
    #                                              /diagnostics (False: a launch file)
    nominal: str | None = None                   # YAML of ./xytable identify: the controller's
    #                                              nominal model
    experiment: str = 'track'                    # track (trajectory + controller) | identify | frf
    plant: str = 'appendix'                      # a named plant (xytable_hw_sim/config/plants):
    #                                              appendix (the paper's model) | rig | ...
    live_port: int = 0                           # --live: the live view's Foxglove WebSocket
    #                                              port (0: no live view)


def repo_root() -> str:
    """The repository root (XYTABLE_ROOT from ./xytable, else the working directory)."""
    return os.environ.get('XYTABLE_ROOT', os.getcwd())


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
    params = _run_defaults(spec, overrides)
    try:
        sets, traj = _apply_sets(spec, params, sets)
    except (ValueError, OSError, KeyError) as exc:
        raise RunError(f'configuration refused: {exc}', EXIT_CONFIG) from None
    dt = sample_period_s(spec.sample_rate_hz)
    n = total_samples(traj, dt)
    ctl, sim = params[CONTROLLER_NODE], params[HARDWARE_NODE]
    lo, hi = extent(traj, dt)     # the controller's soft travel limits: the task + a margin
    given = sets.get(CONTROLLER_NODE, {})
    if 'safety.travel_min_m' not in given:
        ctl['safety.travel_min_m'] = [v - SOFT_LIMIT_MARGIN_M for v in lo]
    if 'safety.travel_max_m' not in given:
        ctl['safety.travel_max_m'] = [v + SOFT_LIMIT_MARGIN_M for v in hi]
    if 'initial_position_m' not in sets.get(HARDWARE_NODE, {}):
        sim['initial_position_m'] = list(start_position(traj))
    bag = new_bag(spec, f'{spec.scenario}_s{spec.seed}')
    info = {'scenario': spec.scenario, 'seed': spec.seed, 'clock_mode': spec.clock_mode,
            'sample_rate_hz': spec.sample_rate_hz, 'cycles': spec.cycles,
            'project_version': VERSION, 'sets': list(spec.sets), 'ripple': spec.ripple,
            'total_samples': n, 'hardware': spec.hardware, 'plant': spec.plant,
            'nominal_file': spec.nominal,
            'parameters': params}
    return PreparedRun(spec, params, bag, n, info)


def _run_defaults(spec: RunSpec, overrides: dict) -> dict[str, dict]:
    """Every node's packaged parameters with the scenario and the run's options over them."""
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
    rec = recorder_params(spec, CONTROL_TOPICS, linger)
    return {HARDWARE_NODE: sim, CONTROLLER_NODE: ctl, TRAJECTORY_NODE: trj, RECORDER_NODE: rec}


def _apply_sets(spec: RunSpec, params: dict[str, dict], sets: dict[str, dict]):
    """--set (checked against each node's schema) and --nominal over the defaults, then the
    checks across nodes and parameters: (the checked sets, the trajectory)."""
    schemas = {HARDWARE_NODE: hardware_schema(spec), CONTROLLER_NODE: controller_schema(),
               TRAJECTORY_NODE: trajectory_schema(), RECORDER_NODE: RECORDER_PARAMS}
    sets = check_sets(sets, schemas, 'this run', './xytable identify')
    if spec.nominal:
        params[CONTROLLER_NODE].update(nominal_overrides(spec.nominal))
    for node, given in sets.items():
        params[node].update(given)
    ctl, trj, sim = params[CONTROLLER_NODE], params[TRAJECTORY_NODE], params[HARDWARE_NODE]
    if float(ctl['sample_rate_hz']) != float(trj['sample_rate_hz']) or \
            float(ctl['sample_rate_hz']) != float(sim['sample_rate_hz']):
        raise ValueError('sample_rate_hz differs between the nodes; use --sample-rate')
    traj = trajectory_params_from_params(trj)
    controller_config_from_params(ctl)
    validate_hardware(spec, sim)
    return sets, traj


# The topics a run's publishers put on the rig (relative names; the recorder waits for them).
RUN_TOPICS = (T.CLOCK_TOPIC, T.ENCODER_TOPIC, T.SETPOINT_TOPIC, T.TRUTH_TOPIC, T.REFERENCE_TOPIC,
              T.CONTROLLER_STATE_TOPIC)
# ... and the standard ones of the controller and the trajectory (not an experiment node's)
CONTROL_TOPICS = RUN_TOPICS + T.STANDARD_TOPICS


def check_spec(spec: RunSpec) -> None:
    """The options every experiment shares (hardware, port, mode, rate, priority)."""
    try:
        kind = hardware_kind(spec.hardware)
    except ValueError as exc:
        raise RunError(str(exc), EXIT_CONFIG) from None
    if spec.port and not kind.board:
        raise RunError(f'--port needs a hardware with a board: --hardware {board_kinds()}',
                       EXIT_CONFIG)
    if spec.clock_mode not in ('lockstep', 'realtime'):
        raise RunError(f'--mode {spec.clock_mode!r}: allowed lockstep | realtime', EXIT_CONFIG)
    refusal = sample_rate_refusal(spec.sample_rate_hz)
    if refusal:
        raise RunError(refusal, EXIT_CONFIG)
    if not 0 <= spec.live_port <= 65535:
        raise RunError(f'--live {spec.live_port}: allowed 1 .. 65535 (a TCP port)', EXIT_CONFIG)
    if not 0 <= spec.rt_priority <= 99:
        raise RunError(f'--rt-priority {spec.rt_priority}: allowed 0 (off) .. 99', EXIT_CONFIG)
    if not -1 <= spec.cpu_latency_us <= 1_000_000:
        raise RunError(f'--cpu-latency-us {spec.cpu_latency_us}: allowed -1 (off) .. 1000000',
                       EXIT_CONFIG)


def realtime_env(spec: RunSpec, label: str) -> dict[str, str]:
    """The scheduling a process of the run asks for (xytable_common.scheduling): in realtime
    the sample loop's processes (RT_PROCESSES) get SCHED_FIFO and hold the CPUs' wake-up
    latency bound; nothing else, and nothing in lockstep."""
    out: dict[str, str] = {}
    if spec.clock_mode != 'realtime' or label not in RT_PROCESSES:
        return out
    if spec.rt_priority:
        # SingleThreadedExecutor unless XYTABLE_EXECUTOR=events: the EventsExecutor halves
        # the per-message cost but can hold a ready setpoint behind its other callbacks for
        # longer than the watchdog allows (the measurement: BENCHMARKS.md).
        out['XYTABLE_RT_PRIORITY'] = str(spec.rt_priority)
    if spec.cpu_latency_us >= 0:
        out['XYTABLE_CPU_LATENCY_US'] = str(spec.cpu_latency_us)
    return out


def hardware_params(spec: RunSpec, ready: dict[str, int]) -> dict:
    """The hardware node's parameters for a run, with its named plant; it starts
    sampling once the subscriptions in ``ready`` (topic -> count) are matched."""
    from xytable_hw_sim.plants import named_plant
    sim = hardware_defaults(spec)
    try:
        sim.update(named_plant(spec.plant))
    except (ValueError, OSError) as exc:
        raise RunError(str(exc), EXIT_CONFIG) from None
    sim.update(clock_mode=spec.clock_mode, sample_rate_hz=spec.sample_rate_hz, seed=spec.seed,
               ripple_enabled=spec.ripple, required_subscribers=2,
               commander_listens=not spec.inject,   # the injector relays the setpoints
               wait_for_subscribers=[f'{t}={n - (t == T.DIAGNOSTICS_TOPIC and not spec.supervised)}'
                                     for t, n in ready.items()],
               recorder_lag_limit=400)      # realtime: only the recorder's readiness
    return sim


def recorder_params(spec: RunSpec, topics, linger: float) -> dict:
    """The recorder's parameters: ready once the publishers of ``topics`` (relative names;
    no /clock in realtime, no truth from a kind without one) and both /diagnostics are matched."""
    lockstep = spec.clock_mode == 'lockstep'
    published = [T.absolute(t) for t in topics
                 if not (t == T.CLOCK_TOPIC and not lockstep)
                 and not (t == T.TRUTH_TOPIC and not hardware_kind(spec.hardware).truth)]
    published.append(f'{T.DIAGNOSTICS_TOPIC}=2')      # the hardware's and the controller's
    return {'flush_period_s': 0.25, 'linger_s': linger, 'compression': 'none',
            'poll_period_s': 0.01, 'log_time': 'clock' if lockstep else 'arrival',
            'wait_for_publishers': published}


def new_bag(spec: RunSpec, name: str) -> str:
    """The bag directory of a run (``--bag`` or runs/<time>_<name>); refused if it exists."""
    stamp = datetime.datetime.now().strftime('%Y%m%d-%H%M%S')
    bag = spec.bag or os.path.join(repo_root(), 'runs', f'{stamp}_{name}')
    if os.path.exists(bag):
        raise RunError(f'--bag {bag} exists already; bags are never overwritten', EXIT_CONFIG)
    return bag
