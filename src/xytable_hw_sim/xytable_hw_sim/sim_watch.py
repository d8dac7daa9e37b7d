"""The emulator node's start and its guard on the commander (a mixin of
:class:`sim_node.XYTableSimNode`): the poll that starts sampling once the graph is ready
(the encoder's subscribers, ``wait_for_subscribers``, the commander's handshake), the watch
for a second setpoint publisher while sampling, the pause services, and /diagnostics.

Pause and step (lockstep): services ``~/pause`` and ``~/resume`` (std_srvs/Trigger) and
``~/step`` (xytable_msgs/Step, N samples) hold and release the sample clock (emulator.py);
``start_paused`` holds it from sample 0. The state is on ``table/paused`` (std_msgs/Bool,
transient local), so the controller and ``./xytable run`` do not take the pause for a lost
hardware, and in the /diagnostics key ``paused``. While the clock is held the state is said
again every ``HELD_REPEAT_S``: a hold is a sign of life only while it is repeated, so a
controller learns of a held hardware that died (its process killed mid-pause) as it learns of
a silent one, not after DDS's participant lease.
"""
from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray
from std_msgs.msg import Bool
from xytable_contract.topics import ENCODER_TOPIC, SETPOINT_TOPIC
from xytable_common.commander_watch import sample_listeners, setpoint_publishers
from xytable_common.node_utils import diagnostic_status
from xytable_contract.codes import HARDWARE_STATUS

from xytable_hw_sim import conversions


# Periodic diagnostics summarise the newest samples only: their percentiles cost about 0.5 ms
# over 5000 samples, 0.15 ms over 1000, and run between two samples. The final report at the
# end of the run covers all of them.
STATS_WINDOW = 1000
HELD_REPEAT_S = 0.25     # while the clock is held, table/paused is said again this often [s]


class SimWatch:
    """Start, commander guard, pause services, /diagnostics and the log."""

    _held_said_at = 0.0       # when table/paused was last said (time.monotonic) [s]

    def _on_poll(self) -> None:
        core = self.core
        if not core.active and not core.started:
            core.poll(False)              # configured, not activated: waits for activate
            return
        if core.started or core.finished:
            if core.started and not core.finished:
                self._check_commander()
                if core.paused or not core.active:
                    now = time.monotonic()
                    if now >= self._held_said_at + HELD_REPEAT_S:
                        self._publish_held()
            core.poll(False)
            return
        subs = self._enc_pub.get_subscription_count()
        verdict = core.poll(self._graph_ready(subs))
        if verdict == 'start':
            self._wall_offset_s = time.time() - time.monotonic()
            self.get_logger().info(f'armed for the commander {self.guard.commander}')
        elif verdict == 'timeout':
            self.get_logger().error(
                f'only {subs} of {self._required} subscribers on {ENCODER_TOPIC} after '
                f'{core.gate.start_timeout_s} s; is the controller running?'
                + (f' ({self._unarmed})' if self._unarmed else ''))
            self._failed = True
        elif verdict == 'wait' and not core.gate.settling:
            self._log_waiting(subs)

    def _check_commander(self) -> None:
        """While sampling: nobody beside the commander on table/setpoint (a node that joins
        without a commander, with required_subscribers 0, arms on the first that comes)."""
        pubs = setpoint_publishers(self)
        if not self.guard.armed and not self.guard.commander_node:
            if pubs and self.guard.handshake(pubs) is None:
                self.get_logger().info(f'armed for the commander {self.guard.commander}')
            return
        reason = self.guard.check_graph(pubs)
        if reason:
            self.core.intrusion(reason)

    def _graph_ready(self, subs: int) -> bool:
        """Both modes: the commander's setpoint publisher is matched, alone (a realtime run
        must not lose its first setpoints to discovery; xytable_contract.commander), its node
        subscribes to the samples (a count of subscribers can be met by anyone's), and every
        wait_for_subscribers entry is; the gate adds the recorder's readiness."""
        self._unarmed = ''
        if subs < self._required or not all(
                self.count_subscribers(t) >= c for t, c in self._extra_waits):
            return False
        if self._required == 0:
            return True
        self._unarmed = self.guard.handshake(setpoint_publishers(self),
                                             listeners=sample_listeners(self)
                                             if self._commander_listens else None) or ''
        return not self._unarmed

    def _log_waiting(self, subs: int) -> None:
        self.get_logger().info(
            f'waiting: {subs}/{self._required} subscribers on {ENCODER_TOPIC}, '
            f'{self.count_publishers(SETPOINT_TOPIC)} setpoint publisher(s), '
            + ', '.join(f'{t} {self.count_subscribers(t)}/{c}' for t, c in self._extra_waits)
            + ('' if self.core.gate.recorder_ready else ', recorder not ready')
            + (f'; not armed: {self._unarmed}' if self._unarmed else ''),
            throttle_duration_sec=0.5)

    # ------------------------------------------------------------------- pause services
    def _publish_held(self) -> None:
        """table/paused: the sample clock is held (~/pause, ~/step, or the node inactive), so
        the controller and ./xytable run take the silence for no lost hardware."""
        self._held_said_at = time.monotonic()
        self._paused_pub.publish(Bool(data=self.core.paused or not self.core.active))

    def _on_held(self) -> None:
        """The clock holds by itself (pause_at_sample): said as a pause's answer says it."""
        self._publish_held()
        self._publish_diagnostics()

    def _clock_service(self, res, success: bool, message: str):
        """A pause/resume/step answered: the new state out at once (table/paused, a report)."""
        res.success, res.message = success, message
        if success:
            self._publish_held()
            self._publish_diagnostics()
        return res

    def _on_step(self, req, res):
        success, message, res.sample = self.core.step(int(req.samples))
        return self._clock_service(res, success, message)

    # ------------------------------------------------------------------- reporting
    def _publish_diagnostics(self) -> None:
        level, message, values = self.core.diagnostic_values(STATS_WINDOW)
        values['cpu_s'] = f'{time.process_time():.3f}'
        values['commander'] = str(self.guard.commander or self.guard.commander_node or '')
        values['intrusions'] = self.guard.intrusions
        values['paused'] = self.core.paused
        values['lifecycle_refused'] = self.lifecycle_refused
        values['intruders'] = ', '.join(f'{n} (gid {g})' for g, n in self.guard.intruders.items())
        arr = DiagnosticArray()
        arr.header.stamp = conversions.stamp(self.core.t_ns(self.core.k))   # the sample clock
        arr.status = [diagnostic_status(HARDWARE_STATUS, self._frame, level, message, values)]
        self._diag_pub.publish(arr)

    def _log(self, level: str, text: str) -> None:
        # one call site per severity: rclpy refuses a call site whose severity changes
        if level == 'error':
            self.get_logger().error(text)
        elif level == 'warn':
            self.get_logger().warning(text)
        else:
            self.get_logger().info(text)
