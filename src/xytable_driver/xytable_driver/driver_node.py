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
* board reset (a HELLO with a new boot id while running): fault latched; ``~/rearm`` re-arms;
* CRC errors, lost frames (sequence gaps), malformed frames: counted on /diagnostics;
* setpoints outside the wire's int16 range: rejected and counted, never sent.
"""
from __future__ import annotations

import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.clock import Clock as RclClock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger
from xytable_common import contract
from xytable_common.node_utils import (ConfigError, declare_schema, diagnostic_status, HotPath,
                                       parse_subscriber_waits, EXIT_RUNTIME_FAULT, log_info,
                                       run_node)
from std_msgs.msg import UInt64
from xytable_msgs.msg import AmplifierSetpoint, EncoderSample
from builtin_interfaces.msg import Time

from xytable_contract import wire as P
from xytable_contract.topics import run_end_reason, run_length
from xytable_contract.codes import HARDWARE_NODE, HARDWARE_STATUS
from xytable_driver.params import driver_schema
from xytable_driver.transport import open_transport


def _stamp(t_ns: int) -> Time:
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


class DriverNode(Node):
    """Bridges the board's wire protocol and the rig's ROS topics."""

    def __init__(self) -> None:
        super().__init__(HARDWARE_NODE)    # the same node name as the emulator: a drop-in
        self.done = False
        self.exit_code = 0
        rate = self._configure()
        self._tx = P.Sequencer()
        self._parser = P.FrameParser()
        self._lock = threading.Lock()
        self.counts = {'samples': 0, 'setpoints_sent': 0, 'rejected_range': 0, 'board_resets': 0,
                       'board_timeouts': 0, 'link_write_errors': 0}
        self._board = {}
        self._boot_id = None
        self._armed = False
        self._fault = ''
        self._board_fault = ''      # the board's latched amplifier fault (protocol FAULT)
        self._last_rx = time.monotonic()
        self._last_counts = (0, 0)
        self._last_k = -1
        self._finished = False
        self._finish_deadline = None
        self._recorded = -1
        self._held_setpoint = None        # lockstep: waiting for the recorder to catch up
        self._recorder_wait_since = None
        self._connect()
        wall = RclClock(clock_type=ClockType.STEADY_TIME)
        self._created = time.monotonic()
        self._ready_since = None
        self._last_probe = 0.0
        self.create_timer(0.02, self._on_poll, clock=wall)
        self.create_timer(self._diag_period, self._publish_diagnostics, clock=wall)
        self._running = True
        self._reader = threading.Thread(target=self._read_loop, name='board-reader', daemon=True)
        self._reader.start()
        log_info(self, f'driver on {self._port}: {self._mode} at {rate:g} Hz; waiting for the board '
                       f'and {self._required} subscriber(s)')

    def _configure(self) -> float:
        """Declare the schema (xytable_driver.params) and open the board's port; the rate."""
        p = declare_schema(self, driver_schema())
        self._port, self._baud, self._mode = p['port'], p['baud'], p['clock_mode']
        rate = p['sample_rate_hz']
        self._cap = p['max_samples']
        self._max_samples = self._cap     # the sample to finish at (0: none yet)
        watchdog_s = p['setpoint_timeout_s']
        self._board_timeout = p['board_timeout_s']
        self._required = p['required_subscribers']
        waits = p['wait_for_subscribers']
        self._start_timeout = p['start_timeout_s']
        self._frame_id = p['frame_id']
        self._diag_period = p['diagnostics_period_s']
        self._lag_limit = p['recorder_lag_limit']
        self._recorder_timeout = p['recorder_timeout_s']
        if not self._port:
            raise ConfigError('xytable driver: parameter port is empty; give the board port, e.g. '
                              '-p port:=/dev/ttyUSB0 or -p port:=udp:192.0.2.10:9870')
        self._extra_waits = parse_subscriber_waits(waits)
        self._dt = 1.0 / rate
        self._period_ns = int(round(1e9 * self._dt))
        self._watchdog_samples = max(1, int(round(watchdog_s / self._dt + 0.4999)))
        try:
            self._link = open_transport(self._port, self._baud)
        except (OSError, ValueError) as exc:
            raise ConfigError(f'xytable driver: cannot open port {self._port!r}: {exc}') from None
        return rate

    def _connect(self) -> None:
        """Publishers, the sample path's subscriptions, the rearm service."""
        qos = contract.STREAM_QOS
        self._enc_pub = self.create_publisher(EncoderSample, contract.ENCODER_TOPIC, qos)
        self._clock_pub = self.create_publisher(Clock, contract.CLOCK_TOPIC, contract.CLOCK_QOS)
        self._diag_pub = self.create_publisher(DiagnosticArray, contract.DIAGNOSTICS_TOPIC,
                                               contract.DIAGNOSTICS_QOS)
        # The sample path (setpoints to the board, the recorder's progress: readiness and
        # lockstep flow control, and the end of run) is served by a HotPath.
        self.hot_path = HotPath(self)
        self.hot_path.subscribe(AmplifierSetpoint, contract.SETPOINT_TOPIC,
                                lambda msg, _info: self._on_setpoint(msg),
                                qos if self._mode == 'lockstep' else contract.REALTIME_SETPOINT_QOS)
        self.hot_path.subscribe(UInt64, contract.RECORDER_PROGRESS_TOPIC,
                                lambda msg, _info: self._on_progress(msg), qos)
        self.hot_path.subscribe(UInt64, contract.RUN_END_TOPIC,
                                lambda msg, _info: self._on_run_end(msg), contract.RUN_END_QOS)
        self.create_service(Trigger, '~/rearm', self._on_rearm)

    # ------------------------------------------------------------------------ the wire
    def _send(self, ftype: int, *fields) -> None:
        try:
            with self._lock:
                self._link.write(P.encode(ftype, self._tx.next(), *fields))
        except OSError as exc:       # pyserial's write timeout is one: the board stopped reading
            self.counts['link_write_errors'] += 1
            if not self._fault:
                self._fault = (f'board link: a frame could not be written ({exc}) after sample '
                               f'{self._last_k}: the board is not reading (hung, or the cable '
                               'pulled); not commanding, the board\'s watchdog zeroes the current')
                self.get_logger().error(self._fault)
                self._publish_fault_sample()
                self._publish_diagnostics()

    def _read_loop(self) -> None:
        while self._running:
            try:
                data = self._link.read(0.05)
            except OSError:
                time.sleep(0.05)
                continue
            if not data:
                continue
            for frame in self._parser.feed(data):
                self._last_rx = time.monotonic()
                self._on_frame(frame)

    def _on_frame(self, f: P.Frame) -> None:
        if f.type == P.HELLO:
            boot_id, _fw, state = f.fields
            if self._boot_id is not None and boot_id != self._boot_id and self._armed:
                self.counts['board_resets'] += 1
                self._fault = f'board reset (boot id {self._boot_id:#x} -> {boot_id:#x}); re-arm'
                self._armed = False
                self._parser.reset_sequence()
                self.get_logger().error(self._fault)
                self._publish_fault_sample()
            self._boot_id = boot_id
        elif f.type == P.SAMPLE:
            k, cx, cy, status = f.fields
            if self._finished:
                return
            self._last_counts = (cx, cy)
            self._last_k = k
            self.counts['samples'] += 1
            if self._max_samples and k >= self._max_samples:
                self._finish()
                return
            self._publish_sample(k, cx, cy, EncoderSample.STATUS_FAULT if (status or self._fault)
                                 else EncoderSample.STATUS_OK)
        elif f.type == P.COUNTERS:
            names = ('crc_errors', 'seq_gaps', 'late', 'missing', 'rejected', 'saturated', 'faults')
            self._board = dict(zip(names, f.fields))
        elif f.type == P.FAULT:
            k, cause, axes, cx, cy = f.fields
            if not self._board_fault:
                where = ', '.join(f'{a} = {c} counts' for i, (a, c) in enumerate((('x', cx), ('y', cy)))
                                  if axes & (1 << i)) or f'x = {cx}, y = {cy} counts'
                self._board_fault = (f'{P.FAULT_CAUSES.get(cause, f"cause {cause}")} at sample '
                                     f'{k}: {where}')
                self.get_logger().error(f'board tripped: {self._board_fault}')

    def _publish_sample(self, k: int, cx: int, cy: int, status: int) -> None:
        t_ns = k * self._period_ns
        msg = EncoderSample(sample=k, sample_period_ns=self._period_ns, x_counts=cx, y_counts=cy,
                            status=status)
        msg.header.stamp = _stamp(t_ns)
        msg.header.frame_id = self._frame_id
        self._enc_pub.publish(msg)
        if self._mode == 'lockstep':
            self._clock_pub.publish(Clock(clock=_stamp(t_ns)))

    def _publish_fault_sample(self) -> None:
        if self._last_k >= 0:
            self._publish_sample(self._last_k, *self._last_counts, EncoderSample.STATUS_FAULT)

    # ------------------------------------------------------------------------- ROS side
    def _on_setpoint(self, msg: AmplifierSetpoint) -> None:
        if not self._armed or self._fault or self._finished:
            return
        if not (-32768 <= msg.x_da <= 32767 and -32768 <= msg.y_da <= 32767):
            self.counts['rejected_range'] += 1
            return
        if self._mode == 'lockstep' and self._lag_limit and \
                self._last_k - self._recorded > self._lag_limit:
            # the board waits for this setpoint: holding it paces the run to the recorder
            self._held_setpoint = msg
            self._recorder_wait_since = self._recorder_wait_since or time.monotonic()
            return
        self._forward(msg)

    def _on_progress(self, msg: UInt64) -> None:
        self._recorded = max(self._recorded, int(msg.data))
        held = self._held_setpoint
        if held is not None and self._last_k - self._recorded <= self._lag_limit:
            self._held_setpoint = self._recorder_wait_since = None
            self._forward(held)

    def _forward(self, msg: AmplifierSetpoint) -> None:
        self._send(P.SETPOINT, int(msg.sample) & 0xFFFFFFFF, int(msg.x_da), int(msg.y_da))
        self.counts['setpoints_sent'] += 1

    def _arm(self) -> None:
        mode = P.MODE_LOCKSTEP if self._mode == 'lockstep' else P.MODE_REALTIME
        self._send(P.ARM, self._period_ns // 1000, mode, self._watchdog_samples)
        self._armed = True
        self._fault = ''
        self._board_fault = ''
        self._last_rx = time.monotonic()

    def _on_poll(self) -> None:
        now = time.monotonic()
        if self._finished:
            # stay until the recorder has written the FINISHED sample (bounded)
            waiting = self._recorded >= 0 and self._recorded < self._last_k and \
                now < self._finish_deadline + min(self._recorder_timeout, 10.0)
            if now >= self._finish_deadline and not waiting:
                self.done = True
            return
        if self._held_setpoint is not None and now - self._recorder_wait_since > self._recorder_timeout:
            self.get_logger().error(f'recorder silent for {self._recorder_timeout} s at sample '
                                    f'{self._last_k}; continuing without waiting for it')
            self._lag_limit = 0
            held, self._held_setpoint = self._held_setpoint, None
            self._forward(held)
        if self._boot_id is None and now - self._last_probe > 0.2:
            # Announce ourselves (a UDP board learns its peer from the first datagram); STOP
            # is harmless to an idle board.
            self._send(P.STOP)
            self._last_probe = now
        if not self._armed and not self._fault:
            subs = self._enc_pub.get_subscription_count()
            ready = (self._boot_id is not None and subs >= self._required
                     and all(self.count_subscribers(t) >= c for t, c in self._extra_waits)
                     and (not self._lag_limit or self._recorded >= 0))
            if ready:
                self._ready_since = self._ready_since or now
                if now - self._ready_since > 0.3:
                    self._arm()
                    log_info(self, 'board armed: sampling started')
            elif now - self._created > self._start_timeout:
                why = 'no HELLO from the board' if self._boot_id is None else 'too few subscribers'
                self.get_logger().error(f'not started after {self._start_timeout} s: {why}')
                self.exit_code = EXIT_RUNTIME_FAULT
                self.done = True
            return
        if self._armed and not self._fault and now - self._last_rx > self._board_timeout:
            self.counts['board_timeouts'] += 1
            self._fault = (f'board silent for {now - self._last_rx:.2f} s after sample '
                           f'{self._last_k} (cable pulled?)')
            self.get_logger().error(self._fault + '; not commanding')
            self._publish_fault_sample()
            self._publish_diagnostics()

    def _finish(self) -> None:
        self._finish_deadline = time.monotonic() + 0.5   # before _finished: the poll reads it
        self._finished = True
        self._send(P.STOP)
        self._publish_sample(self._last_k, *self._last_counts, EncoderSample.STATUS_FINISHED)
        self._publish_diagnostics()
        log_info(self, f'finished after {self._last_k} samples '
                       f'({run_end_reason(self._max_samples, self._cap)})')

    def _on_run_end(self, msg: UInt64) -> None:
        """The controller said the run's length (the contract's run end); the board's next
        sample at or past it finishes the run."""
        end = run_length(self._cap, int(msg.data))
        if end != self._max_samples:
            self._max_samples = end
            self.get_logger().info(f'the run ends at sample {end}')

    def _on_rearm(self, request, response):
        if self._boot_id is None:
            response.success, response.message = False, 'no board seen'
            return response
        self._arm()
        response.success, response.message = True, f're-armed at sample {self._last_k}'
        return response

    def _publish_diagnostics(self) -> None:
        p = self._parser
        if self._finished:
            level, message = DiagnosticStatus.OK, 'finished'
        elif self._fault or self._board_fault:
            level, message = (DiagnosticStatus.ERROR,
                              f'FAULT latched: {self._fault or self._board_fault}')
        elif not self._armed:
            level, message = DiagnosticStatus.OK, 'waiting for the graph'
        else:
            level, message = DiagnosticStatus.OK, 'running'
        values = dict(self.counts, sample=max(self._last_k, 0), clock_mode=self._mode,
                      port=self._port, crc_errors_host=p.crc_errors, lost_frames_host=p.seq_gaps,
                      bad_frames_host=p.bad_frames, fault=bool(self._fault) or bool(self._board.get('faults')),
                      fault_reason=self._fault or self._board_fault, max_samples=self._max_samples)
        values.update({f'board_{k}': v for k, v in self._board.items()})
        for key in ('late', 'missing', 'saturated', 'rejected', 'faults'):
            values[key] = self._board.get(key, 0)
        arr = DiagnosticArray()
        arr.header.stamp = _stamp(max(self._last_k, 0) * self._period_ns)
        arr.status = [diagnostic_status(HARDWARE_STATUS, self._frame_id, level,
                                        message, values)]
        self._diag_pub.publish(arr)

    def safe_stop(self) -> None:
        """Zero current on every way out: STOP to the board, close the port."""
        self._running = False
        try:
            self._send(P.STOP)
        except OSError:
            pass
        self._reader.join(timeout=1.0)
        self._link.close()


def main(args=None) -> int:
    """Entry point of ``ros2 run xytable_driver driver_node``."""
    return run_node(DriverNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
