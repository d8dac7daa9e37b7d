"""ROS 2 node running the paper's controller (``ros2 run xytable_control controller_node``).

Subscribes ``table/encoder`` (EncoderSample) and ``trajectory/reference`` (ReferenceChunk);
publishes ``table/setpoint`` (AmplifierSetpoint, sample k + 1 for encoder sample k),
``controller/state`` (ControllerState) and /diagnostics. The numerics are in
:mod:`controller`; this node checks its inputs, converts and publishes.

What to do with each encoder sample is the pure policy of :mod:`input_gate`: a repeated
sample is answered with the setpoint already sent (a hardware resend); an older one is
ignored; samples that never arrived are bridged by the Kalman prediction (up to
``max_bridged_samples`` in a row, adaptation paused); a hardware fault, a longer gap, a missing
or non-finite reference, a sample period that differs from the configured one, or a
non-finite result make the controller hold the safe output (0 DA counts) for that sample. In
realtime a burst (after a host stall) is acted on at its newest sample, its older samples
observed by the Kalman filter. All is on /diagnostics.

The node subscribes to ``table/encoder`` only once the first reference chunk is in: the
hardware starts sampling when that subscription is matched, so a run never starts with
samples held for want of a reference.
"""
from __future__ import annotations

import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from lifecycle_msgs.msg import State as LifecycleState, TransitionEvent
from std_msgs.msg import Bool, UInt64
from xytable_common import contract
from xytable_common.live_params import LiveParameters
from xytable_common.hot_path import HotPath
from xytable_common.node_utils import (ConfigError, declare_schema, diagnostic_status, log_info,
                                       Throttle)
from xytable_common.runner import run_node
from xytable_msgs.msg import (AmplifierSetpoint, ControllerState, EncoderSample,
                              ReferenceChunk)

from xytable_control import conversions
from xytable_control.compiled import make_controller
from xytable_control.friction_model import parameter_names
from xytable_control.handling import HandlingTimes
from xytable_control.input_gate import (ArrivalTiming, controller_status, EncoderInput,
                                        InputGate)
from xytable_control.reference_buffer import ReferenceBuffer
from xytable_control.rejoin import Rejoin
from xytable_control.schemas import controller_schema
from xytable_control.standard_topics import decimation, StandardTopics
from xytable_control.settings import (controller_config_from_params, describe_controller,
                                      retuned, safety_from_params, save_parameter_vector)


JOIN_WARN_S = 5.0        # without a reference: how often to say why it is not sampling [s]
HW_LOST_REPORT_S = 0.5   # with the hardware silent: how often to report it [s]


class ControllerNode(Node):
    """Kalman prediction + Slotine-Li adaptive friction compensation at the sample rate."""

    def __init__(self) -> None:
        super().__init__('xytable_controller')
        self.done = False
        self.exit_code = 0
        schema = controller_schema()
        params = declare_schema(self, schema)
        self._frame = params['frame_id']
        self._hw_timeout = params['hardware_timeout_s']
        try:
            self._cfg = controller_config_from_params(params)
            self._core = make_controller(self._cfg, params['engine'])
            self._safety = safety_from_params(params)
        except (ValueError, OSError) as exc:
            raise ConfigError(f'{self.get_name()}: {exc}') from None
        # the gains, adaptation, robust options and safety limits: settable during the run
        self._live = LiveParameters(self, schema, params,
                                    lambda changes: retuned(self._cfg, self._safety, changes))
        self._save_file = params['save_parameters_file']
        self._ref_wait = params['reference_wait_s']
        self._period_ns = int(round(self._cfg.sample_period_s * 1e9))
        self._state_packer = conversions.ControllerStatePacker(self._frame,
                                                               self._cfg.friction_model)
        self._setpoint_packer = conversions.SetpointPacker(self._frame)
        self._standard = StandardTopics(
            self, self._frame, decimation(params['sample_rate_hz'], params['standard_rate_hz']),
            tuple(c.da_gain_counts_per_n for c in self._cfg.calibration))
        self._gate = InputGate(self._period_ns, int(params['max_bridged_samples']))
        # a re-entry after the hardware held zero current (rejoin.py)
        self._rejoin = Rejoin(params['rejoin_time_s'], params['rejoin_acceleration_mps2'],
                              self._cfg.sample_period_s)
        self._rejoin_pending = False
        self._arrivals = ArrivalTiming()
        self._handling = HandlingTimes()
        self._taken_ns = 0                 # when the sample being handled was taken
        self._refs = ReferenceBuffer(
            int(round(params['reference_horizon_s'] / self._cfg.sample_period_s)))
        self._last_setpoint: AmplifierSetpoint | bytes | None = None   # for resends
        self._warn_held, self._warn_ignored = Throttle(1.0), Throttle(1.0)
        self._pending: tuple[EncoderSample, float] | None = None
        self._last_rx = None
        self._done_at = None
        self._last_stamp = conversions.stamp(0)
        self._hw_lost = False
        self._hw_lost_report = 0.0
        self.counts = {k: 0 for k in ('non_finite', 'saturated', 'setpoints_resent')}
        self._join_warn_at = time.monotonic() + JOIN_WARN_S
        self._connect(params['clock_mode'])
        from rclpy.clock import Clock as RclClock, ClockType
        wall = RclClock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.01, self._on_watch, clock=wall)
        # /diagnostics once a second: of the sample clock in lockstep (the same reports, in
        # number and content, however fast the run goes), of the wall in realtime
        self._diag_every = max(1, int(round(1.0 / self._cfg.sample_period_s)))
        self._lockstep = params['clock_mode'] == 'lockstep'
        if not self._lockstep:
            self.create_timer(1.0, self._publish_diagnostics, clock=wall)
        self.get_logger().info(describe_controller(self._cfg, params['clock_mode']))
        if hasattr(self._core, 'first_call_s'):   # paid here, before the first sample
            self.get_logger().info(f'engine compiled: first call (compile or cache load) '
                                   f'{self._core.first_call_s:.2f} s')

    def _connect(self, clock_mode: str) -> None:
        """Publishers and the sample path's subscriptions (the reference first, so that a
        chunk taken in the same wait as an encoder sample is in before the sample is acted
        on); the executor serves timers, parameters and services between samples."""
        qos = contract.STREAM_QOS
        encoder_qos = (contract.REALTIME_ENCODER_QOS if clock_mode == 'realtime'
                       else qos)
        self._sp_pub = self.create_publisher(AmplifierSetpoint, contract.SETPOINT_TOPIC, qos)
        self._req_pub = self.create_publisher(UInt64, contract.REFERENCE_REQUEST_TOPIC, qos)
        # the run's length, to the hardware (it finishes there: the contract's run end)
        self._end_pub = self.create_publisher(UInt64, contract.RUN_END_TOPIC, contract.RUN_END_QOS)
        self._state_pub = self.create_publisher(ControllerState, contract.CONTROLLER_STATE_TOPIC, qos)
        self._diag_pub = self.create_publisher(DiagnosticArray, contract.DIAGNOSTICS_TOPIC,
                                               contract.DIAGNOSTICS_QOS)
        dt = self._cfg.sample_period_s
        self.hot_path = HotPath(self, margin_s=0.5 * dt)
        if clock_mode == 'realtime':
            # the executor's housekeeping (timers, parameters: ~0.4 ms at 1 kHz here) right
            # after a sample is answered, never across the next sample's arrival
            self.hot_path.set_deadline(
                lambda: None if self._last_rx is None else self._last_rx + dt, None)
        self.hot_path.subscribe(ReferenceChunk, contract.REFERENCE_TOPIC,
                                lambda raw, _info: self._on_reference(raw),
                                contract.REFERENCE_QOS, raw=True)
        self._encoder_qos, self._realtime = encoder_qos, clock_mode == 'realtime'
        # a lockstep hardware paused (~/pause, ~/step) is silent, not lost
        self._hw_paused = False
        self.create_subscription(Bool, contract.PAUSED_TOPIC, self._on_paused,
                                 contract.RUN_END_QOS)
        # the managed hardware's transitions: one that leaves 'active' held zero current
        self.create_subscription(TransitionEvent, contract.HARDWARE_TRANSITION_TOPIC,
                                 self._on_hw_transition, 10)
        self._encoder_sub = None       # _join(): once the first reference chunk is in

    def _join(self) -> None:
        """Subscribe to the encoder: the controller joins the sample loop only once it holds
        the reference's first chunk. The hardware starts sampling when the controller's
        encoder subscription is matched, so no run starts with samples the controller must
        hold for want of a reference (in realtime the trajectory's first chunk can reach the
        controller after the hardware's first samples)."""
        # taken as CDR and decoded with struct (conversions.encoder_from_cdr): the rosidl
        # message's Python setters cost more than the rest of taking a sample
        # realtime: a burst after a host stall is handed over whole (batch)
        handler = ((lambda taken: self._on_taken(taken)) if self._realtime
                   else (lambda raw, info: self._on_taken([(raw, info)])))
        self._encoder_sub = self.hot_path.subscribe(EncoderSample, contract.ENCODER_TOPIC,
                                                    handler, self._encoder_qos, raw=True,
                                                    batch=self._realtime)
        self.get_logger().info(f'reference in (the first {len(self._refs)} of '
                               f'{self._refs.total} samples): subscribed to '
                               f'{contract.ENCODER_TOPIC}')

    def _on_taken(self, taken: list) -> None:
        """Encoder messages as taken from DDS (their handling time starts here)."""
        self._taken_ns = time.perf_counter_ns()
        self._on_burst(self._decoded(taken))

    def _decoded(self, taken: list) -> list:
        """[(raw, info)] -> [(EncoderView, info)]; what does not decode is counted, logged
        and dropped (it never reaches the loop)."""
        out = []
        for raw, info in taken:
            try:
                out.append((conversions.encoder_from_cdr(raw), info))
            except ValueError as exc:
                self._gate.counts['malformed'] += 1
                self.get_logger().error(f'{contract.ENCODER_TOPIC}: {exc}; dropped',
                                        throttle_duration_sec=5.0)
        return out

    # ------------------------------------------------------------------------ callbacks
    def _on_reference(self, raw: bytes) -> None:
        period_ns, total, samples = conversions.reference_from_cdr(raw)
        if period_ns != self._period_ns:
            self._gate.counts['period_mismatch'] += 1
            self.get_logger().error(
                f'reference generated for {period_ns} ns, controller runs at '
                f'{self._period_ns} ns: set the same sample_rate_hz on both nodes',
                throttle_duration_sec=5.0)
            return
        if self._refs.add(total, conversions.unpack_samples(samples), self._gate.last):
            self._end_pub.publish(UInt64(data=int(total)))
        if self._encoder_sub is None:
            self._join()
        if self._pending is not None and self._refs.ready(int(self._pending[0].sample)):
            msg, self._pending = self._pending[0], None
            self._act(msg)

    def _on_encoder(self, msg: EncoderSample) -> None:
        if self._hw_lost:
            self._hw_lost = False
            self.get_logger().info('encoder samples are arriving again')
        k = int(msg.sample)
        if msg.status == EncoderSample.STATUS_FINISHED:
            if self._done_at is None:
                self.get_logger().info(f'hardware finished at sample {k}')
                # the run's final counters, while the recorder still records (a composed
                # lockstep run can end before the 1 s diagnostics timer first fires)
                self._publish_diagnostics()
            self._req_pub.publish(UInt64(data=contract.REFERENCE_DONE))
            # stay a moment so that the DONE request reaches the trajectory node
            self._done_at = self._done_at or time.monotonic() + 0.3
            return
        try:
            self._on_sample(msg, k)
        finally:
            horizon = self._refs.request(k)
            if horizon is not None:   # keep the trajectory streaming ahead, after the setpoint
                self._req_pub.publish(UInt64(data=horizon))

    def _on_burst(self, taken: list) -> None:
        """Realtime: the encoder samples of one wake-up. The newest is acted on; the older ones
        it supersedes (a burst after a host stall) are observed: their measurements correct
        the Kalman filter (input_gate.py)."""
        now, wall_ns = time.monotonic(), time.time_ns()
        self._last_rx = now
        for m, info in taken:
            received = info.get('received_timestamp') if info else None
            self._arrivals.note(int(m.sample), now,
                                (wall_ns - received) * 1e-9 if received else None)
        if len(taken) <= 1:          # the usual case: one sample a wake-up
            if taken:
                self._on_encoder(taken[0][0])
            return
        newest, observed = self._gate.burst(
            [EncoderInput(int(m.sample), m.status, m.sample_period_ns, m) for m, _ in taken])
        for d in observed:
            self._core.bridge(d.bridged)
            self._core.observe((d.payload.x_counts, d.payload.y_counts))
        self._on_encoder(newest.payload)

    def _on_sample(self, msg: EncoderSample, k: int) -> None:
        if self._pending is not None:
            waiting = self._pending[0]
            if k == int(waiting.sample):
                self._gate.counts['resends'] += 1   # a repeat of the sample waiting for its reference
                return
            self._pending = None              # a newer sample: the waiting one is acted on now
            self._act(waiting)
        self._gate.push(EncoderInput(k, msg.status, msg.sample_period_ns, msg))
        msg = self._gate.take()[1].payload
        k = int(msg.sample)
        if k > self._gate.last and not self._refs.ready(k) and self._ref_wait > 0.0:
            self._pending = (msg, time.monotonic() + self._ref_wait)   # lockstep: wait for it
            return
        self._act(msg)

    def _act(self, msg: EncoderSample) -> None:
        """Decide (input gate), compute or hold, publish the setpoint and the state."""
        k = int(msg.sample)
        ref_next = self._refs.next_for(k)
        d = self._gate.decide(EncoderInput(k, msg.status, msg.sample_period_ns),
                              ref_next is not None)
        if d.action == 'resend':
            if self._last_setpoint is not None:
                self._sp_pub.publish(self._last_setpoint)
                self.counts['setpoints_resent'] += 1   # a second message of one sample
            return
        if d.action == 'ignore':
            if self._warn_ignored():
                self.get_logger().warn(f'encoder {d.reason}: ignored')
            return
        self._last_stamp = msg.header.stamp
        if self._live.pending:             # a sample boundary: retune before computing it
            self._retune(k, msg.header.stamp)
        ref_now = self._refs.take(k)
        counts = (msg.x_counts, msg.y_counts)
        if self._rejoin_pending and d.action == 'step':
            self._start_rejoin(k, counts, ref_now or ref_next)
        if self._rejoin.k0 >= 0 and self._rejoin.active(k):
            ref_now = self._rejoin.apply(k, ref_now)
            ref_next = self._rejoin.apply(k + 1, ref_next)
        if self._safety_tripped(k, msg, counts, ref_now):
            return
        if d.bridged:
            self._core.bridge(d.bridged)
        out = None
        if d.action == 'step':
            out = self._core.update(counts, *ref_next[:3], adapt=d.adapt, defer_adaptation=True)
            if not out.ok:
                self.counts['non_finite'] += 1
                d = self._gate.hold(k, 'non-finite control output')
            elif out.saturated[0] or out.saturated[1]:
                self.counts['saturated'] += 1
        status = ControllerState.STATUS_OK
        if d.action == 'hold':
            out = self._core.hold(counts if out is None else None) or out
            status = (ControllerState.STATUS_STOPPED if msg.status == EncoderSample.STATUS_FAULT
                      else ControllerState.STATUS_HOLD)
            if msg.status == EncoderSample.STATUS_FAULT:
                self._rejoin_pending = True   # zero current: re-enter once it is cleared
            if self._warn_held():
                self.get_logger().warn(f'sample {k}: holding zero output ({d.reason})')
            da = (0, 0)
        else:
            da = out.da
        self._publish_output(msg.header.stamp, k, da, status, out, ref_now)

    def _send(self, sp) -> None:
        """Publish a setpoint; one that answers a sample just taken ends its handling time."""
        self._sp_pub.publish(sp)
        if self._taken_ns:
            self._handling.note(time.perf_counter_ns() - self._taken_ns)
            self._taken_ns = 0
        self._last_setpoint = sp

    def _retune(self, k: int, stamp) -> None:
        """Apply the tunable parameters set since the last sample, from sample ``k`` on."""
        changes = self._live.take()
        try:
            self._cfg, self._safety = retuned(self._cfg, self._safety, changes)
        except ValueError as exc:          # checked when set: not expected
            self.get_logger().error(f'parameter change {changes} not applied: {exc}')
            return
        self._core.retune(self._cfg)
        self._live.applied(changes, k, stamp.sec * 1_000_000_000 + stamp.nanosec)

    def _publish_output(self, stamp, k: int, da, status: int, out, ref_now) -> None:
        """The setpoint first (what the hardware waits for), then the record-only state."""
        sp = self._setpoint_packer.pack(stamp.sec, stamp.nanosec, k + 1, int(da[0]), int(da[1]))
        self._send(sp)
        self._core.adapt_deferred()      # the parameter update, out of the setpoint's latency
        t_ns = stamp.sec * 1_000_000_000 + stamp.nanosec
        # record-only stream: packed to CDR directly (conversions.ControllerStatePacker)
        self._state_pub.publish(self._state_packer.pack(
            k, t_ns, self._core.mode_code, status, self._cfg.direction_dependent, out, ref_now,
            self._core.theta))
        if self._standard.due(k):
            self._standard.publish(t_ns, out.position_measured_m, out.velocity_estimate_mps, da,
                                   None if ref_now is None else ref_now[0])
        if self._lockstep and k and k % self._diag_every == 0:
            self._publish_diagnostics()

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
        sp = AmplifierSetpoint(sample=k + 1, x_da=0, y_da=0)
        sp.header.stamp = Time(sec=msg.header.stamp.sec, nanosec=msg.header.stamp.nanosec)
        sp.header.frame_id = self._frame
        self._send(sp)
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
        if bool(msg.data) != self._hw_paused:
            self._hw_paused = bool(msg.data)
            self.get_logger().info('the hardware holds the sample clock (paused or inactive)'
                                   if self._hw_paused else 'the hardware samples again')

    def _on_watch(self) -> None:
        now = time.monotonic()
        if self._hw_paused and self._last_rx is not None:
            self._last_rx = now            # the pause is nobody's silence
        if self._encoder_sub is None:
            if now > self._join_warn_at:
                self._join_warn_at = now + JOIN_WARN_S
                why = ('only chunks for another sample period came (set the same '
                       'sample_rate_hz on both nodes)' if self._gate.counts['period_mismatch']
                       else 'is the trajectory node running?')
                self.get_logger().warning(
                    f'no usable reference on {contract.REFERENCE_TOPIC} yet: not subscribed '
                    f'to {contract.ENCODER_TOPIC} (the hardware waits) until one arrives; {why}')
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


def main(args=None) -> int:
    """Entry point of ``ros2 run xytable_control controller_node``."""
    return run_node(ControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
