"""The controller node's supervision (a mixin of :class:`controller_node.ControllerNode`):
the motion safety's trip, the re-entry after zero current, the hardware's pauses and
lifecycle transitions, its silence (the watchdog timer), /diagnostics and the safe stop.
Every method runs on the node's own state; none is on the sample's computation."""
from __future__ import annotations

import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import State as LifecycleState, TransitionEvent
from std_msgs.msg import Bool
from xytable_contract.topics import ENCODER_TOPIC, REFERENCE_TOPIC
from xytable_common.node_utils import diagnostic_status, log_info
from xytable_msgs.msg import EncoderSample

from xytable_control.controller_sample_path import STATE_BATCH_S
from xytable_control.friction_model import parameter_names
from xytable_control.input_gate import controller_status
from xytable_control.param_files import save_parameter_vector

JOIN_WARN_S = 5.0        # without a reference: how often to say why it is not sampling [s]
HW_LOST_REPORT_S = 0.5   # with the hardware silent: how often to report it [s]
# A held hardware says so again every 0.25 s (xytable_hw_sim.sim_watch.HELD_REPEAT_S); a hold
# not said again for this long is no longer believed: the hardware may have died mid-pause [s]
PAUSE_FRESH_S = 1.0


class ControllerWatch:
    """Safety trip, rejoin, the hardware's state and silence, diagnostics, safe stop."""

    _paused_seen = 0.0       # when table/paused last said True (time.monotonic) [s]

    def _start_watch(self, params: dict) -> None:
        """The supervision's state and timers (on the wall clock)."""
        from rclpy.clock import Clock, ClockType
        self._hw_timeout = params['hardware_timeout_s']
        self._save_file = params['save_parameters_file']
        self._last_rx = None               # when the last encoder sample was taken
        self._done_at = None               # when to end, once the hardware finished
        self._hw_lost = False
        self._hw_lost_report = 0.0
        self._join_warn_at = time.monotonic() + JOIN_WARN_S
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        # /diagnostics once a second: of the sample clock in lockstep (the same reports, in
        # number and content, however fast the run goes), of the wall in realtime
        self._diag_every = max(1, int(round(1.0 / self._cfg.sample_period_s)))
        if params['clock_mode'] != 'lockstep':
            self.create_timer(1.0, self._publish_diagnostics, clock=wall)

    def _safety_tripped(self, k: int, msg: EncoderSample, counts, ref_now) -> bool:
        """Following error and soft travel limits (safety.py): on a trip, zero current once,
        then no more commands, so that the hardware's watchdog latches its fault too."""
        if self._safety.trip:
            return True
        if msg.status != EncoderSample.STATUS_OK:
            return False
        measured = (self._core.counts_to_position(0, counts[0]),
                    self._core.counts_to_position(1, counts[1]))
        if not self._safety.check(k, measured, ref_now[0] if ref_now is not None else None):
            return False
        self.get_logger().error(f'SAFETY TRIP, {self._safety.trip}: zero current, not '
                                'commanding any more (restart the controller to clear it)')
        self._send(self._setpoint_packer.pack(msg.header.stamp.sec, msg.header.stamp.nanosec,
                                              k + 1, 0, 0))
        self._core.hold()
        self._publish_diagnostics()
        return True

    def _start_rejoin(self, k: int, counts, ref) -> None:
        """Re-enter the reference from the table's state at sample k (rejoin.py)."""
        self._rejoin_pending = False
        q = (self._core.counts_to_position(0, counts[0]),
             self._core.counts_to_position(1, counts[1]))
        v = (self._core.filters[0].velocity_mps, self._core.filters[1].velocity_mps)
        self._rejoin.start(k, q, v, ref)
        self._safety.allow_return(k + self._rejoin.samples, q)   # it may be outside them
        e = self._rejoin.e0
        self.get_logger().info(
            f'sample {k}: commanding again after zero current; rejoining the reference from '
            f'the table\'s state (offset x {1e3 * e[0]:.1f} mm, y {1e3 * e[1]:.1f} mm) over '
            f'{self._rejoin.duration_s:g} s')

    def _on_hw_transition(self, msg: TransitionEvent) -> None:
        if msg.start_state.id == LifecycleState.PRIMARY_STATE_ACTIVE:
            self._rejoin_pending = True
            self.get_logger().info(f'the hardware left active ({msg.goal_state.label}): zero '
                                   'current until it is active again')

    def _on_paused(self, msg: Bool) -> None:
        if msg.data:
            self._paused_seen = time.monotonic()
        if bool(msg.data) != self._hw_paused:
            self._hw_paused = bool(msg.data)
            self.get_logger().info('the hardware holds the sample clock (paused or inactive)'
                                   if self._hw_paused else 'the hardware samples again')

    def _on_watch(self) -> None:
        now = time.monotonic()
        if self._states and now - self._states_since >= STATE_BATCH_S:
            self.flush_states()            # a batch that a stall or the end left short
        if (self._hw_paused and self._last_rx is not None
                and now - self._paused_seen < PAUSE_FRESH_S):
            self._last_rx = now            # the pause is nobody's silence, while it is said
        if self._encoder_sub is None:
            if now > self._join_warn_at:
                self._join_warn_at = now + JOIN_WARN_S
                why = ('only chunks for another sample period came (set the same '
                       'sample_rate_hz on both nodes)' if self._gate.counts['period_mismatch']
                       else 'is the trajectory node running?')
                self.get_logger().warning(
                    f'no usable reference on {REFERENCE_TOPIC} yet: not subscribed '
                    f'to {ENCODER_TOPIC} (the hardware waits) until one arrives; {why}')
            return
        if self._done_at is not None:
            if now >= self._done_at:
                self.done = True
            return
        if self._pending is not None and now > self._pending[1]:
            msg, _ = self._pending
            self._pending = None
            self.get_logger().error(f'reference for sample {msg.sample + 1} did not arrive within '
                                    f'reference_wait_s = {self._ref_wait} s')
            self._act(msg)
        if self._last_rx is not None and not self._hw_lost and now - self._last_rx > self._hw_timeout:
            self._hw_lost = True
            self._hw_lost_report = 0.0
            self.get_logger().error(f'no encoder sample for {self._hw_timeout} s after sample '
                                    f'{self._gate.last}: hardware gone? Not commanding.')
        if self._hw_lost and now >= self._hw_lost_report:
            # Repeated while the hardware stays silent: one report is easily missed by a
            # monitor (or a recorder) that joins or drops it, and no sample clock paces it.
            self._hw_lost_report = now + HW_LOST_REPORT_S
            self._publish_diagnostics()

    def _publish_diagnostics(self) -> None:
        level, message, values = controller_status(
            dict(self._gate.counts, **self.counts, bad_reference=self._refs.bad),
            self._safety.trip, self._hw_lost,
            self._gate.last)
        values.update(self._arrivals.values())
        values.update(self._handling.values())
        values.update(self._update_times.values())
        values.update(cpu_s=f'{time.process_time():.3f}', mode=self._cfg.mode,
                      friction_model=self._cfg.friction_model, buffered_reference=len(self._refs),
                      rejoins=len(self._rejoin.started),
                      rejoin_samples=' '.join(map(str, self._rejoin.started)),
                      rejoin_duration_s=f'{self._rejoin.duration_s:g}')
        arr = DiagnosticArray()
        arr.header.stamp = Time(sec=self._last_stamp.sec,     # the sample clock
                                nanosec=self._last_stamp.nanosec)
        arr.status = [diagnostic_status('xytable_controller', self._frame, level, message, values)]
        self._diag_pub.publish(arr)

    def safe_stop(self) -> None:
        """Save the adapted parameters and report the final counters."""
        self.flush_states()
        if self._save_file:
            save_parameter_vector(self._save_file, self._core.theta, parameter_names(), {
                'mode': self._cfg.mode, 'friction_model': self._cfg.friction_model,
                'direction_dependent': self._cfg.direction_dependent,
                'last_sample': self._gate.last})
            log_info(self, f'adapted parameters saved to {self._save_file}')
        if self._done_at is not None:
            return          # the final report went out with the hardware's FINISHED sample
        try:
            self._publish_diagnostics()
        except Exception:  # noqa: BLE001 - context may already be shut down
            pass
