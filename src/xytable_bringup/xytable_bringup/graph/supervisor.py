"""Running a prepared experiment (:func:`xytable_bringup.graph.run.prepare`) through the node graph:
recorder, trajectory, controller and the hardware (a kind of :mod:`hardware_kinds`, with an
emulated board where it needs one) as separate processes with parameter files, or composed in
one (``--compose``). The supervisor follows the run, stops everything in order at the end, on
Ctrl-C or when a node dies, keeps the run's files beside the bag, and gives the exit code: 0,
2 (configuration) or 3 (a fault during the run, named)."""
from __future__ import annotations

import faulthandler
import os
import signal
import sys
import time

from xytable_contract.codes import HARDWARE_STATUS

from xytable_bringup.graph.nodes import Graph, NodeProcess
from xytable_bringup.graph.hardware_kinds import HARDWARE_LABEL
from xytable_bringup.graph.processes import Launch
from xytable_bringup.graph.run import EXIT_CONFIG, EXIT_FAULT, FINISH_WAIT_S, PreparedRun, RunError
from xytable_contract.codes import HARDWARE_NODE
from xytable_control.settings import CONTROLLER_NODE


MONITOR_CLOSE_S = 20.0     # the supervisor's own rclpy teardown, at most [s]


class _Monitor:
    """An in-process rclpy node that watches /diagnostics and the graph for the supervisor."""

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from xytable_common.qos import DIAGNOSTICS_QOS
        from xytable_contract.topics import DIAGNOSTICS_TOPIC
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
        self.node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, self._on_diag,
                                      DIAGNOSTICS_QOS)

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


def execute(prep: PreparedRun, out=sys.stdout) -> int:
    """Run the prepared graph; return the exit code (0 = the run completed)."""
    spec = prep.spec
    run = Launch(prep)
    say = (lambda *a: None) if spec.quiet else (lambda msg: print(msg, file=out, flush=True))
    interrupted = {'flag': False}

    def on_signal(signum, _frame):
        interrupted['flag'] = True
    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    monitor = None
    try:
        what = (f'{spec.experiment} {prep.info.get("axes")}: {prep.total_samples} samples'
                if spec.experiment in ('identify', 'frf')
                else f'run {spec.scenario}: {spec.cycles} cycles')
        say(f'[xytable] {what}, {spec.clock_mode}, {spec.sample_rate_hz:g} Hz, seed {spec.seed}, '
            f'ROS domain {run.domain}')
        run.start()
        monitor = _Monitor(run.domain)
        code, message = _supervise(run.graph, monitor, prep, interrupted, say)
    except RunError as exc:
        code, message = exc.code, str(exc)
    finally:
        run.stop()
        if monitor is not None:
            # a `./xytable run` once did not exit after its run had ended, where it waited is
            # not known; if it is this teardown, it ends bounded, with every thread's stack
            faulthandler.dump_traceback_later(MONITOR_CLOSE_S, exit=True)
            monitor.close()
            faulthandler.cancel_dump_traceback_later()
        for s, h in old.items():
            signal.signal(s, h)
        run.keep_files()
    if message:
        print(f'[xytable] {message}', file=sys.stderr, flush=True)
    return code


def _check_alive(graph: Graph, labels: list[str]) -> None:
    for label in labels:
        n = graph.get(label)
        if n is not None and n.returncode is not None and n.returncode != 0:
            code = EXIT_CONFIG if n.returncode == EXIT_CONFIG else EXIT_FAULT
            raise RunError(f'{label} node stopped before the run ({n.describe_exit()}):\n'
                           f'{n.log_tail()}', code)


def _hardware_started(graph: Graph, monitor: _Monitor) -> bool:
    """Has the hardware begun sampling? (its diagnostics, or its log if they are not seen yet)"""
    hw = monitor.last.get(HARDWARE_STATUS, {})
    if hw and hw.get('_message') != 'waiting for the graph':
        return True
    return 'sampling started' in _hardware_process(graph).log_tail(40)


def _hardware_process(graph: Graph) -> NodeProcess:
    """The process of the hardware side: the hardware node, or the composed rig."""
    return graph.get(HARDWARE_LABEL) or graph.get('rig')


def _supervise(graph: Graph, monitor: _Monitor, prep: PreparedRun, interrupted: dict,
               say) -> tuple[int, str]:
    """Follow the run to its end, a node's death or Ctrl-C: (exit code, message)."""
    watch = _Progress(prep, say)
    while True:
        monitor.spin(0.1)
        if not watch.started:
            # Before sampling starts a node that stops is a start-up failure (e.g. refused
            # configuration); the hardware gives up by itself after start_timeout_s.
            if interrupted['flag']:
                return 130, 'interrupted before the run started'
            _check_alive(graph, ['recorder', 'trajectory', 'controller', 'injector',
                                 HARDWARE_LABEL, 'rig'])
            watch.started = _hardware_started(graph, monitor)
        hw = monitor.last.get(HARDWARE_STATUS, {})
        watch.report(graph, hw)
        if interrupted['flag']:
            return 130, 'interrupted (Ctrl-C): nodes stopped, bag closed'
        if watch.stalled(hw):
            ctl = monitor.last.get('xytable_controller', {})
            return EXIT_FAULT, (f'no progress for {prep.spec.stall_timeout_s:g} s at sample '
                                f'{hw.get("sample")}: hardware: {hw.get("_message")}; '
                                f'controller: {ctl.get("_message")}; stopped the run')
        emu = _hardware_process(graph)
        if emu.returncode is not None:
            return _hardware_ended(graph, monitor, prep, emu)
        for label in ('controller', 'trajectory', 'recorder', 'injector'):
            n = graph.get(label)
            # a node exits 0 only once it saw the end of the run
            if n is not None and n.returncode not in (None, 0):
                return _node_died(graph, monitor, prep, label, n)


class _Progress:
    """The run's progress line and its stall detector."""

    def __init__(self, prep: PreparedRun, say) -> None:
        self.prep, self.say = prep, say
        self.t0 = time.monotonic()
        self.last_print = 0.0
        self.started = False
        self.last_sample, self.last_progress = None, self.t0
        self.said_final = False
        self.cpu_marked = False

    def report(self, graph: Graph, hw: dict) -> None:
        now = time.monotonic()
        if now - self.last_print > 0.5:
            for n in graph.nodes:
                n.sample_cpu()
        final = hw.get('_message') == 'finished' and not self.said_final
        if final or (not self.cpu_marked and int(hw.get('sample', 0) or 0) >= 1):
            self.cpu_marked = True          # the sampling window's ends (nodes.sampling_cpu)
            for n in graph.nodes:
                n.mark_cpu()
        if (now - self.last_print > 1.0 or final) and hw:
            self.said_final = self.said_final or final     # the last line: said once, at once
            k, total = int(hw.get('sample', 0)), self.prep.total_samples
            self.say(f'[xytable] sample {k}/{total} ({100.0 * k / max(total, 1):.0f} %), '
                     f'{hw.get("_message", "")}, late {hw.get("late")}, missing '
                     f'{hw.get("missing")}, saturated {hw.get("saturated")}, {now - self.t0:.1f} s')
            self.last_print = now

    def stalled(self, hw: dict) -> bool:
        """No new sample for stall_timeout_s (only once the hardware's diagnostics are heard:
        a monitor that has not yet discovered the hardware must not take that for a stall).
        A finished hardware waits (bounded, <= 10 s) for the recorder to report its last
        sample before it exits: that is its end, not a stall. A paused lockstep hardware
        (~/pause, ~/step) holds its sample clock, and an inactive one (lifecycle deactivate)
        samples nothing: neither is a stall."""
        now, sample = time.monotonic(), hw.get('sample')
        if (sample != self.last_sample or hw.get('paused') == 'True'
                or hw.get('lifecycle') == 'inactive'):
            self.last_sample, self.last_progress = sample, now
            return False
        grace = FINISH_WAIT_S if hw.get('_message') == 'finished' else 0.0
        return (sample is not None and self.started
                and now - self.last_progress > self.prep.spec.stall_timeout_s + grace)


def _hardware_ended(graph: Graph, monitor: _Monitor, prep: PreparedRun, emu) -> tuple[int, str]:
    """The hardware process ended: the end of the run, or its death."""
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
    # The others finish by themselves on the FINISHED sample; one that missed it (a loaded
    # machine) is stopped with SIGINT, which is an orderly end too.
    graph.wait_all(['controller', 'trajectory'], timeout_s=5.0)
    graph.wait_all(['recorder'], timeout_s=60.0)    # it ends once its backlog is written
    graph.wait_all(['live'], timeout_s=5.0)         # it serves the end for its linger_s
    graph.stop(order=['board', 'controller', 'injector', 'trajectory', 'live'], grace_s=15.0,
               kill_rest=False)
    graph.stop(order=['recorder'], grace_s=15.0)          # last: it records what they sent
    bad = [n for n in graph.nodes if n.returncode not in (0, None)]
    hung = _hung_at_exit(graph, bad, prep.bag)
    logs = ', '.join(os.path.join(prep.bag, 'xytable', f'{n.label}.log') for n in hung)
    if [n for n in bad if n not in hung]:
        return EXIT_FAULT, '; '.join(f'{n.label}: {n.describe_exit()}' for n in bad)
    if hung:
        return 0, ('WARNING: the run is complete (the hardware finished, the recorder closed '
                   'the bag), but ' + ', '.join(n.label for n in hung) + ' did not exit after '
                   'it (SIGINT and SIGTERM had no effect) and was killed. Where it hung: every '
                   'thread\'s stack at the end of ' + logs)
    return 0, ''


def _hung_at_exit(graph: Graph, bad: list, bag: str) -> list:
    """The nodes that did their part of a completed run and then hung on the way out: killed
    by the final stop (they ignored SIGINT and SIGTERM). Their stack is in their log
    (SIGUSR1, faulthandler). The run is complete when the bag is closed:
    - the controller, the trajectory or the injector, with the recorder ended cleanly;
    - the recorder itself once its progress file says its bag is closed (written after the
      summary and metadata.yaml), so that nothing it recorded was lost.
    The hardware never counts: its end is the run's."""
    rec = graph.get('recorder')
    if rec is None:
        return []
    closed = rec.returncode == 0 or (rec in bad and rec.killed and recorder_closed(bag))
    if not closed:
        return []
    return [n for n in bad if n.killed and n.label in ('controller', 'trajectory', 'injector',
                                                       'recorder')]


def recorder_closed(bag: str) -> bool:
    """The recorder's progress file says the bag was closed (summary and metadata written)."""
    from xytable_bag.repair import recorder_progress
    return bool((recorder_progress(bag) or {}).get('closed'))


def _node_died(graph: Graph, monitor: _Monitor, prep: PreparedRun, label: str,
               n) -> tuple[int, str]:
    """A node other than the hardware died during the run. Let the hardware's watchdog trip
    and record a second of the coast-down at zero current. The trip comes when the hardware
    notices the silence, which can be later than the death (e.g. while it waited for a slow
    recorder), so wait for the fault itself, bounded."""
    timeout = float(prep.params[HARDWARE_NODE].get('lockstep_timeout_s', 2.0))
    deadline = time.monotonic() + timeout + 10.0
    while time.monotonic() < deadline and _hardware_process(graph).returncode is None:
        monitor.spin(0.1)
        if monitor.last.get(HARDWARE_STATUS, {}).get('fault') == 'True':
            monitor.spin(1.0)
            break
    hw = monitor.last.get(HARDWARE_STATUS, {})
    return EXIT_FAULT, (f'{label} node died ({n.describe_exit()}) at sample '
                        f'{hw.get("sample")}; hardware: {hw.get("_message")}.\n'
                        f'{n.log_tail()}')
