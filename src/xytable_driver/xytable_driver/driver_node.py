"""ROS 2 driver node for an amplifier/encoder board (``ros2 run xytable_driver driver_node``).

It exposes exactly the emulator's ROS interface — ``table/encoder`` out, ``table/setpoint`` in,
/clock (lockstep) and /diagnostics — and talks to the board over the wire protocol of
:mod:`xytable_contract.wire` on a serial port or UDP (``port`` parameter). Swapping the emulator for a board
is therefore one argument: the controller, trajectory, recorder and analysis do not change.
There is no ``table/truth``: a real rig has no truth to publish.

Safety on the host side, on top of the board's own watchdog:

* board silent for ``board_timeout_s`` (cable pulled, board off): encoder samples with
  STATUS_FAULT (last counts) so the controller stops commanding, no more setpoints sent,
  /diagnostics ERROR;
* board reset (a HELLO with a new boot id while running): fault latched until deactivate ->
  activate;
* CRC errors, lost frames (sequence gaps), malformed frames: counted on /diagnostics;
* setpoints outside the wire's int16 range: rejected and counted, never sent.

A managed node (xytable_common.managed): configure opens the port and waits for the board's
HELLO (``handshake_timeout_s``); activate arms the board once the graph is ready (ARM); deactivate
sends STOP (zero current, sampling stops); activate after a fault is the reset: the commander
handshake, then ARM, and the board resumes at the next sample with the fault cleared.

The start, the watch on the board and the commander, the run's end and /diagnostics are
:mod:`driver_watch`.
"""
from __future__ import annotations

import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock as RclClock, ClockType
from rosgraph_msgs.msg import Clock
from std_msgs.msg import UInt64
from xytable_common.cdr import clock_cdr
from xytable_common.commander_watch import commander_handshake, setpoint_publishers
from xytable_common.hot_path import HotPath
from xytable_common.managed import ManagedHardware, TransitionRefused
from xytable_common.node_utils import (ConfigError, declare_schema, parse_subscriber_waits,
                                       EXIT_RUNTIME_FAULT, log_info)
from xytable_common.qos import (CLOCK_QOS, DIAGNOSTICS_QOS, REALTIME_SETPOINT_QOS, RUN_END_QOS,
                                STREAM_QOS)
from xytable_common.runner import run_node
from xytable_contract import wire as P
from xytable_contract.codes import HARDWARE_NODE
from xytable_contract.commander import CommanderGuard
from xytable_contract.params import sample_period_s
from xytable_contract.run_gate import RunGate
from xytable_contract.topics import (CLOCK_TOPIC, DIAGNOSTICS_TOPIC, ENCODER_TOPIC,
                                     RECORDER_PROGRESS_TOPIC, RUN_END_TOPIC, SETPOINT_TOPIC)
from xytable_msgs.msg import AmplifierSetpoint, EncoderSample

from xytable_driver.board_session import BoardSession
from xytable_driver.driver_watch import DriverWatch, stamp
from xytable_driver.params import driver_schema
from xytable_driver.transport import open_transport

class DriverNode(DriverWatch, ManagedHardware):
    """Bridges the board's wire protocol and the rig's ROS topics."""

    def __init__(self) -> None:
        super().__init__(HARDWARE_NODE)    # the same node name as the emulator: a drop-in
        self._done = False
        self._failed = False
        self.session: BoardSession | None = None     # built by configure
        self.guard = CommanderGuard(SETPOINT_TOPIC)
        self._unarmed = ''
        self._reader = None
        self._link = None
        self._p = declare_schema(self, driver_schema())
        # The sample path (setpoints to the board, the recorder's progress: readiness and
        # lockstep flow control, and the end of run) is served by a HotPath.
        self.hot_path = HotPath(self)
        if self._p['autostart']:
            self.autostart()
        else:
            log_info(self, 'unconfigured (autostart false): waiting for the lifecycle '
                           f'transitions, e.g. ros2 lifecycle set /{HARDWARE_NODE} configure')

    @property
    def done(self) -> bool:
        return self._done or self.finalized

    @property
    def exit_code(self) -> int:
        """Non-zero when the board never started or someone beside the commander commanded."""
        intruded = self.session is not None and self.session.intruded
        return EXIT_RUNTIME_FAULT if self._failed or intruded else 0

    # ------------------------------------------------------------------- lifecycle
    def configure_hw(self) -> str:
        """The parameters checked, the port opened, the board's HELLO heard."""
        rate = self._configure(self._p)
        self._tx = P.Sequencer()
        self._parser = P.FrameParser()
        self._lock = threading.Lock()
        self._connect()
        wall = RclClock(clock_type=ClockType.STEADY_TIME)
        self._last_probe = 0.0
        self.own(self.create_timer(0.02, self._on_poll, clock=wall))
        self.own(self.create_timer(self._diag_period, self._publish_diagnostics, clock=wall))
        self._running = True
        self._reader = threading.Thread(target=self._read_loop, name='board-reader', daemon=True)
        self._reader.start()
        boot_id = self._board_handshake(self._p['handshake_timeout_s'])
        return (f'driver on {self._port}: board boot id {boot_id:#x}, {self._mode} at '
                f'{rate:g} Hz')

    def activate_hw(self) -> str:
        """The amplifiers enabled: the board is armed once the graph is ready; after a
        deactivate (a fault's reset) only through the commander handshake, at once."""
        s = self.session
        if s.finished:
            raise TransitionRefused(f'the run is finished (at sample {s.last_k})')
        if not s.started:
            s.active = True
            s.gate.created_s = time.monotonic()
            return (f'amplifiers enabled: the board is armed when the graph is ready '
                    f'({self._required} subscriber(s) on {ENCODER_TOPIC})')
        handshake = commander_handshake(self, self.guard)
        s.active = True
        cleared = s.fault or s.board_fault
        self._parser.reset_sequence()
        self._arm()
        self._publish_diagnostics()
        return (f'board armed again at sample {s.last_k}: segment {len(s.segment_starts)} '
                f'starts at sample {s.last_k + 1} {handshake}'
                + (f'; fault cleared ({cleared})' if cleared else ''))

    def deactivate_hw(self) -> str:
        s = self.session
        s.active = False
        if not s.armed:
            return 'inactive'
        self._send(P.STOP)
        s.stopped()
        self._publish_diagnostics()
        return f'STOP sent at sample {s.last_k}: zero current, the board stops sampling'

    def cleanup_hw(self) -> str:
        self._close()
        self.session = None
        return 'port closed'

    # ------------------------------------------------------------------------- set-up
    def _configure(self, p: dict) -> float:
        """The checked parameters, the board's port opened, the session built; the rate."""
        self._port, self._baud, self._mode = p['port'], p['baud'], p['clock_mode']
        rate = p['sample_rate_hz']
        self._required = p['required_subscribers']
        self._commander_listens = p['commander_listens']
        self._frame_id = p['frame_id']
        self._diag_period = p['diagnostics_period_s']
        if not self._port:
            raise ConfigError('xytable driver: parameter port is empty; give the board port, e.g. '
                              '-p port:=/dev/ttyUSB0 or -p port:=udp:192.0.2.10:9870')
        self._extra_waits = parse_subscriber_waits(p['wait_for_subscribers'])
        self._dt = sample_period_s(rate)
        self._period_ns = int(round(1e9 * self._dt))
        self._watchdog_samples = max(1, int(round(p['setpoint_timeout_s'] / self._dt + 0.4999)))
        gate = RunGate(max_samples=p['max_samples'], lag_limit=p['recorder_lag_limit'],
                       recorder_timeout_s=p['recorder_timeout_s'],
                       start_timeout_s=p['start_timeout_s'], created_s=time.monotonic())
        self.session = BoardSession(gate=gate, board_timeout_s=p['board_timeout_s'],
                                    now=time.monotonic())
        try:
            self._link = open_transport(self._port, self._baud)
        except (OSError, ValueError) as exc:
            raise ConfigError(f'xytable driver: cannot open port {self._port!r}: {exc}') from None
        return rate

    def _connect(self) -> None:
        """Publishers, the sample path's subscriptions."""
        qos = STREAM_QOS
        own = self.own
        self._enc_pub = own(self.create_publisher(EncoderSample, ENCODER_TOPIC, qos))
        self._clock_pub = own(self.create_publisher(Clock, CLOCK_TOPIC,
                                                    CLOCK_QOS))
        self._diag_pub = own(self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC,
                                                   DIAGNOSTICS_QOS))
        hot = self.hot_path
        lockstep = self._mode == 'lockstep'      # realtime: every setpoint in by t_k, taken
        own(hot.subscribe(AmplifierSetpoint, SETPOINT_TOPIC, self._on_setpoint,
                          qos if lockstep else REALTIME_SETPOINT_QOS, one=lockstep))
        own(hot.subscribe(UInt64, RECORDER_PROGRESS_TOPIC,
                          lambda msg, _info: self._on_progress(msg), qos))
        own(hot.subscribe(UInt64, RUN_END_TOPIC,
                          lambda msg, _info: self._on_run_end(msg), RUN_END_QOS))

    # ------------------------------------------------------------------------ the wire
    def _send(self, ftype: int, *fields) -> None:
        try:
            with self._lock:
                self._link.write(P.encode(ftype, self._tx.next(), *fields))
        except OSError as exc:       # pyserial's write timeout is one: the board stopped reading
            message = self.session.link_failed(exc)
            if message:
                self._fault(message)

    def _fault(self, message: str) -> None:
        """A host-side fault latched: say so, and tell the controller (STATUS_FAULT)."""
        self.get_logger().error(message)
        self._publish_fault_sample()
        self._publish_diagnostics()

    def _read_loop(self) -> None:
        while self._running:
            try:
                data = self._link.read(0.05)
            except OSError:
                time.sleep(0.05)
                continue
            for frame in self._parser.feed(data) if data else ():
                self._on_frame(frame)

    def _on_frame(self, frame: P.Frame) -> None:
        action = self.session.on_frame(frame, time.monotonic())
        if action is None:
            return
        s = self.session
        if action[0] == 'sample':
            self._publish_sample(s.last_k, *s.last_counts, action[1])
            if s.zeroing:         # an intruder: the host answers with zero current itself
                self._offer(AmplifierSetpoint(sample=s.last_k + 1, x_da=0, y_da=0))
        elif action[0] == 'finish':
            self._finish()
        elif action[0] == 'reset':
            self._parser.reset_sequence()
            self._fault(action[1])
        else:
            self.get_logger().error(action[1])

    def _publish_sample(self, k: int, cx: int, cy: int, status: int) -> None:
        t_ns = k * self._period_ns
        msg = EncoderSample(sample=k, sample_period_ns=self._period_ns, x_counts=cx, y_counts=cy,
                            status=status)
        msg.header.stamp = stamp(t_ns)
        msg.header.frame_id = self._frame_id
        self._enc_pub.publish(msg)
        if self._mode == 'lockstep':
            self._clock_pub.publish(clock_cdr(t_ns))     # serialised here (cdr.clock_cdr)

    def _publish_fault_sample(self) -> None:
        s = self.session
        if s.last_k >= 0:
            self._publish_sample(s.last_k, *s.last_counts, EncoderSample.STATUS_FAULT)

    # ------------------------------------------------------------------------- ROS side
    def _on_setpoint(self, msg: AmplifierSetpoint, info=None) -> None:
        s = self.session
        if s.armed and not s.finished:
            intrusion = self.guard.check_message(
                info.get('publication_sequence_number') if info else None,
                lambda: setpoint_publishers(self))
            if intrusion:                      # never sent to the board
                self._intrusion(intrusion)
                return
        if not s.accepts_setpoint(int(msg.x_da), int(msg.y_da)):
            return
        self._offer(msg)

    def _offer(self, msg: AmplifierSetpoint) -> None:
        """To the board now, or held while the recorder lags (lockstep pacing)."""
        s = self.session
        if self._mode == 'lockstep' and s.gate.recorder_holds(s.last_k, time.monotonic()):
            s.held = msg      # the board waits for this setpoint: holding it paces the run
            return
        self._forward(msg)

    def _on_progress(self, msg: UInt64) -> None:
        s = self.session
        s.gate.progress(int(msg.data))
        if s.held is not None and not s.gate.recorder_holds(s.last_k, time.monotonic()):
            self._forward(s.held)

    def _forward(self, msg: AmplifierSetpoint) -> None:
        self.session.held = None
        self._send(P.SETPOINT, self.session.board_sample(int(msg.sample)) & 0xFFFFFFFF,
                   int(msg.x_da), int(msg.y_da))
        self.session.counts['setpoints_sent'] += 1


def main(args=None) -> int:
    """Entry point of ``ros2 run xytable_driver driver_node``."""
    return run_node(DriverNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
