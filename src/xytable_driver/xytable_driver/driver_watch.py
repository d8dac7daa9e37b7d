"""The driver node's start and watch (a mixin of :class:`driver_node.DriverNode`): the poll
that probes for the board, arms it once the graph is ready (the commander's handshake) and
then watches the board's silence and the setpoint publishers; an intruder's fault; the run's
end; /diagnostics; the safe stop (STOP to the board, the port closed)."""
from __future__ import annotations

import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from std_msgs.msg import UInt64
from xytable_common.commander_watch import sample_listeners, setpoint_publishers
from xytable_common.node_utils import ConfigError, diagnostic_status, log_info
from xytable_contract import wire as P
from xytable_contract.codes import HARDWARE_STATUS
from xytable_msgs.msg import AmplifierSetpoint, EncoderSample

PROBE_PERIOD_S = 0.2     # STOP frames to a board not yet seen (a UDP board learns its peer)


def stamp(t_ns: int) -> Time:
    """A header stamp of t_ns [ns]."""
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


class DriverWatch:
    """Start, board and commander watch, run end, diagnostics."""

    def _board_handshake(self, timeout_s: float) -> int:
        """STOP until the board answers with HELLO (a UDP board learns its peer from the
        first datagram; STOP is harmless to an idle board); its boot id."""
        deadline = time.monotonic() + timeout_s
        while self.session.boot_id is None:
            if time.monotonic() > deadline:
                raise ConfigError(f'no HELLO from the board on {self._port} within {timeout_s:g} '
                                  's (handshake_timeout_s): is it powered and connected, and '
                                  'is the port right?')
            self._send(P.STOP)
            time.sleep(PROBE_PERIOD_S / 4)
        return self.session.boot_id

    def _on_poll(self) -> None:
        now = time.monotonic()
        s = self.session
        if s.finished:
            # stay until the recorder has written the FINISHED sample (bounded)
            self._done = s.gate.exit_check(now, s.last_k) != 'stay'
            return
        if s.held is not None and s.gate.recorder_given_up(now):
            self.get_logger().error(f'recorder silent for {s.gate.recorder_timeout_s} s at sample '
                                    f'{s.last_k}; continuing without waiting for it')
            self._forward(s.held)
        if s.boot_id is None and now - self._last_probe > PROBE_PERIOD_S:
            # Announce ourselves (a UDP board learns its peer from the first datagram); STOP
            # is harmless to an idle board.
            self._send(P.STOP)
            self._last_probe = now
        if not s.active:                 # inactive: nothing to start, nothing to watch
            return
        if not s.started and not s.fault:
            self._poll_start(now)
            return
        message = s.board_silent(now)
        if message:
            self._fault(message + '; not commanding')
        if s.armed and not s.finished:
            intrusion = self.guard.check_graph(setpoint_publishers(self))
            if intrusion:
                self._intrusion(intrusion)

    def _poll_start(self, now: float) -> None:
        s = self.session
        ready = (s.boot_id is not None
                 and self._enc_pub.get_subscription_count() >= self._required
                 and all(self.count_subscribers(t) >= c for t, c in self._extra_waits))
        self._unarmed = ''
        if ready and self._required:     # the commander handshake (xytable_contract.commander)
            self._unarmed = self.guard.handshake(setpoint_publishers(self),
                                                 listeners=sample_listeners(self)
                                                 if self._commander_listens else None) or ''
            ready = not self._unarmed
        verdict = s.gate.start_check(now, ready)
        if verdict == 'start':
            self._arm()
            log_info(self, f'board armed for the commander {self.guard.commander}: sampling '
                           'started')
        elif verdict == 'timeout':
            why = ('no HELLO from the board' if s.boot_id is None else
                   self._unarmed or 'too few subscribers')
            self.get_logger().error(f'not started after {s.gate.start_timeout_s} s: {why}')
            self._failed = True
            self._done = True

    def _arm(self) -> None:
        mode = P.MODE_LOCKSTEP if self._mode == 'lockstep' else P.MODE_REALTIME
        self._send(P.ARM, self._period_ns // 1000, mode, self._watchdog_samples)
        self.session.armed_now(time.monotonic())

    def _intrusion(self, reason: str) -> None:
        """A fault naming the intruder: zero current from the next sample on (the host sends
        it), encoder FAULT, /diagnostics ERROR, a non-zero exit."""
        if self.session.intrusion(reason):
            self._fault(f'{reason}; zero current, fault latched')
            self._offer(AmplifierSetpoint(sample=self.session.last_k + 1, x_da=0, y_da=0))
        else:                      # latched already: an intruder named once its name is known
            self.get_logger().error(reason)

    def _finish(self) -> None:
        s = self.session
        s.finish(time.monotonic())
        self._send(P.STOP)
        self._publish_sample(s.last_k, *s.last_counts, EncoderSample.STATUS_FINISHED)
        self._publish_diagnostics()
        log_info(self, f'finished after {s.last_k} samples ({s.gate.end_reason()})')

    def _on_run_end(self, msg: UInt64) -> None:
        """The controller said the run's length (the contract's run end); the board's next
        sample at or past it finishes the run."""
        if self.session.gate.set_run_end(int(msg.data)):
            self.get_logger().info(f'the run ends at sample {self.session.gate.end}')

    def _publish_diagnostics(self) -> None:
        level, message, values = self.session.status(self._parser, self._mode, self._port)
        values['commander'] = str(self.guard.commander or self.guard.commander_node or '')
        values['intrusions'] = self.guard.intrusions
        values['intruders'] = ', '.join(f'{n} (gid {g})' for g, n in self.guard.intruders.items())
        values['lifecycle_refused'] = self.lifecycle_refused
        arr = DiagnosticArray()
        arr.header.stamp = stamp(max(self.session.last_k, 0) * self._period_ns)
        arr.status = [diagnostic_status(HARDWARE_STATUS, self._frame_id, level,
                                        message, values)]
        self._diag_pub.publish(arr)

    def safe_stop(self) -> None:
        """Zero current on every way out: STOP to the board, close the port."""
        self._close()

    def _close(self) -> None:
        if self._link is None:
            return
        self._running = False
        try:
            self._send(P.STOP)
        except OSError:
            pass
        if self._reader is not None:
            self._reader.join(timeout=1.0)
        self._link.close()
        self._link = None
