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

With the compiled engine the usual sample (the next in order, valid, within the limits) is
answered by one numba kernel, decoding to setpoint (:mod:`sample_kernel`; counted
``nominal_samples``); everything else takes the general path, the python engine's.

The node subscribes to ``table/encoder`` only once the first reference chunk is in: the
hardware starts sampling when that subscription is matched, so a run never starts with
samples held for want of a reference.

The node is three parts: this module (construction and the sample's handling), the wiring of
the sample path (:mod:`controller_sample_path`) and the supervision (:mod:`controller_watch`).
"""
from __future__ import annotations

import time

from rclpy.node import Node
from std_msgs.msg import UInt64
from xytable_contract.topics import REFERENCE_DONE
from xytable_common.live_params import LiveParameters
from xytable_common.node_utils import ConfigError, declare_schema, publish_raw, Throttle
from xytable_common.runner import run_node
from xytable_msgs.msg import ControllerState, EncoderSample

from xytable_control import conversions
from xytable_control.compiled import make_controller
from xytable_control.controller_sample_path import ControllerSamplePath
from xytable_control.controller_watch import ControllerWatch
from xytable_control.handling import HandlingTimes
from xytable_control.input_gate import ArrivalTiming, EncoderInput, InputGate
from xytable_control.reference_buffer import ReferenceBuffer
from xytable_control.rejoin import Rejoin
from xytable_control.schemas import controller_schema
from xytable_control.standard_topics import decimation, StandardTopics
from xytable_control.settings import (controller_config_from_params, describe_controller,
                                      retuned, safety_from_params)


class ControllerNode(ControllerSamplePath, ControllerWatch, Node):
    """Kalman prediction + Slotine-Li adaptive friction compensation at the sample rate."""

    def __init__(self) -> None:
        super().__init__('xytable_controller')
        self.done = False
        self.exit_code = 0
        schema = controller_schema()
        params = declare_schema(self, schema)
        self._frame = params['frame_id']
        try:
            self._cfg = controller_config_from_params(params)
            self._core = make_controller(self._cfg, params['engine'])
            self._safety = safety_from_params(params)
        except (ValueError, OSError) as exc:
            raise ConfigError(f'{self.get_name()}: {exc}') from None
        # the gains, adaptation, robust options and safety limits: settable during the run
        self._live = LiveParameters(self, schema, params,
                                    lambda changes: retuned(self._cfg, self._safety, changes))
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
        self._update_times = HandlingTimes('update')    # the core's part of the handling
        self._taken_ns = 0                 # when the sample being handled was taken
        self._refs = ReferenceBuffer(
            int(round(params['reference_horizon_s'] / self._cfg.sample_period_s)))
        self._nominal = self._nominal_path()   # None: the python engine
        self._last_setpoint: bytes | None = None   # its CDR, for resends
        self._warn_held, self._warn_ignored = Throttle(1.0), Throttle(1.0)
        self._pending: tuple[EncoderSample, float] | None = None
        self._last_stamp = conversions.stamp(0)
        self.counts = dict.fromkeys(('non_finite', 'saturated', 'setpoints_resent',
                                     'nominal_samples'), 0)     # (nominal: sample_kernel.py)
        self._lockstep = params['clock_mode'] == 'lockstep'
        self._start_watch(params)
        self._connect(params['clock_mode'])
        self.get_logger().info(describe_controller(self._cfg, params['clock_mode']))
        if self._nominal is not None:   # paid here, before the first sample
            self.get_logger().info(f'engine compiled: first call (compile or cache load) '
                                   f'{self._core.first_call_s:.2f} s, nominal sample '
                                   f'{self._nominal.first_call_s:.2f} s')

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
        if self._nominal is not None:      # the compiled nominal sample's copy
            self._nominal.add_reference(samples, self._gate.last)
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
            self._req_pub.publish(UInt64(data=REFERENCE_DONE))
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
            out = self._update(counts, ref_next, d.adapt)
        self._conclude(k, msg.status, msg.header.stamp, d, counts, out, ref_now)

    def _conclude(self, k: int, hw_status: int, stamp, d, counts, out, ref_now) -> None:
        """A sample's decision and the core's output (None: no step) -> the output held or
        commanded, published."""
        if out is not None:
            if not out.ok:
                self.counts['non_finite'] += 1
                d = self._gate.hold(k, 'non-finite control output')
            elif out.saturated[0] or out.saturated[1]:
                self.counts['saturated'] += 1
        status = ControllerState.STATUS_OK
        if d.action == 'hold':
            out = self._core.hold(counts if out is None else None) or out
            status = (ControllerState.STATUS_STOPPED if hw_status == EncoderSample.STATUS_FAULT
                      else ControllerState.STATUS_HOLD)
            if hw_status == EncoderSample.STATUS_FAULT:
                self._rejoin_pending = True   # zero current: re-enter once it is cleared
            if self._warn_held():
                self.get_logger().warn(f'sample {k}: holding zero output ({d.reason})')
            da = (0, 0)
        else:
            da = out.da
        self._publish_output(stamp, k, da, status, out, ref_now)

    def _update(self, counts, ref_next, adapt: bool):
        """The core's update (its adaptation deferred past the setpoint), timed."""
        t0 = time.perf_counter_ns()
        out = self._core.update(counts, *ref_next[:3], adapt=adapt, defer_adaptation=True)
        self._update_times.note(time.perf_counter_ns() - t0)
        return out

    def _send(self, sp) -> None:
        """Publish a setpoint; one that answers a sample just taken ends its handling time."""
        publish_raw(self._sp_pub, sp)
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
        self._send(self._setpoint_packer.pack(stamp.sec, stamp.nanosec, k + 1, int(da[0]),
                                              int(da[1])))
        self._core.adapt_deferred()      # the parameter update, out of the setpoint's latency
        t_ns = stamp.sec * 1_000_000_000 + stamp.nanosec
        # record-only stream: packed to CDR directly (conversions.ControllerStatePacker)
        self._publish_state(self._state_packer.pack(
            k, t_ns, self._core.mode_code, status, self._cfg.direction_dependent, out, ref_now,
            self._core.theta))
        self._sample_streams(k, stamp, ref_now,
                             lambda: (out.position_measured_m, out.velocity_estimate_mps, da))


def main(args=None) -> int:
    """Entry point of ``ros2 run xytable_control controller_node``."""
    return run_node(ControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
