"""ROS 2 node running the friction identification experiment
(``ros2 run xytable_control identify_node``), in the controller's place in the graph.

Subscribes ``table/encoder``; publishes ``table/setpoint`` (sample k + 1 for encoder sample k),
``controller/state`` (ControllerState with mode MODE_IDENTIFY: ``phase`` is the experiment's
phase, ``cycle`` its segment, ``position_desired`` the stroke's reference) and /diagnostics.
What to command is the pure :mod:`identification` core; the experiment's length is known in
advance (``./xytable identify`` gives it to the hardware as its run length). A hardware fault
stops the experiment: zero output from then on.
"""
from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from std_msgs.msg import UInt64
from xytable_common.qos import DIAGNOSTICS_QOS, REALTIME_ENCODER_QOS, RUN_END_QOS, STREAM_QOS
from xytable_contract.topics import (CONTROLLER_STATE_TOPIC, DIAGNOSTICS_TOPIC, ENCODER_TOPIC,
                                     RUN_END_TOPIC, SETPOINT_TOPIC)
from xytable_common.hot_path import HotPath
from xytable_common.node_utils import ConfigError, declare_schema, diagnostic_status
from xytable_common.runner import run_node
from xytable_msgs.msg import AmplifierSetpoint, ControllerState, EncoderSample

from xytable_control import conversions
from xytable_control.identification import IdentificationCore
from xytable_contract.codes import IDENTIFY_PHASE_NAMES as PHASE_NAMES
from xytable_control.identify_settings import (experiment_from_params, frf_from_params, frf_schema,
                                               identify_schema)
from xytable_contract.codes import IDENTIFY_NODE
from xytable_contract.codes import FRF_NODE


class IdentifyNode(Node):
    """Constant-velocity and constant-DA strokes, sample by sample."""

    NODE_NAME = IDENTIFY_NODE
    EXPERIMENT = 'identification'

    @staticmethod
    def schema():
        return identify_schema()

    @staticmethod
    def make_core(params):
        return IdentificationCore(experiment_from_params(params))

    def __init__(self) -> None:
        super().__init__(self.NODE_NAME)
        self.done = False
        self.exit_code = 0
        params = declare_schema(self, self.schema())
        self._frame = params['frame_id']
        try:
            self._core = self.make_core(params)
        except ValueError as exc:
            raise ConfigError(f'{self.get_name()}: {exc}') from None
        self._period_ns = int(round(self._core.cfg.sample_period_s * 1e9))
        self._packer = conversions.SetpointPacker(self._frame)
        self._last = -1
        self._last_setpoint = None
        self._stopped = ''
        self._done_at = None
        self._phase = 0
        self._segment = 0
        self._last_stamp = conversions.stamp(0)
        self.counts = {'samples': 0, 'missing': 0, 'saturated': 0, 'period_mismatch': 0}
        qos = STREAM_QOS
        encoder_qos = (REALTIME_ENCODER_QOS if params['clock_mode'] == 'realtime'
                       else qos)
        self._sp_pub = self.create_publisher(AmplifierSetpoint, SETPOINT_TOPIC, qos)
        self._state_pub = self.create_publisher(ControllerState, CONTROLLER_STATE_TOPIC,
                                                qos)
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC,
                                               DIAGNOSTICS_QOS)
        # the experiment's length, to the hardware (the contract's run end; kept for late joiners)
        self._end_pub = self.create_publisher(UInt64, RUN_END_TOPIC, RUN_END_QOS)
        self._end_pub.publish(UInt64(data=int(self._core.total)))
        self.hot_path = HotPath(self)
        # realtime: a burst after a host stall is handed over whole, and the newest acted on
        # (the older ones count as missing)
        self.hot_path.subscribe(EncoderSample, ENCODER_TOPIC,
                                lambda taken: self._on_encoder(taken[-1][0]), encoder_qos,
                                batch=True)
        from rclpy.clock import Clock as RclClock, ClockType
        wall = RclClock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.05, self._on_watch, clock=wall)
        self.create_timer(1.0, self._publish_diagnostics, clock=wall)
        c = self._core
        axes = getattr(c.cfg, 'identify', None) or c.cfg.measure
        self.get_logger().info(
            f'{self.EXPERIMENT} of {", ".join(axes)}: {len(c.segments)} segments, '
            f'{c.total} samples ({c.total * c.cfg.sample_period_s:.1f} s) at '
            f'{1.0 / c.cfg.sample_period_s:g} Hz, {params["clock_mode"]} input')

    def _on_encoder(self, msg: EncoderSample) -> None:
        k = int(msg.sample)
        if msg.status == EncoderSample.STATUS_FINISHED:
            if self._done_at is None:
                self.get_logger().info(f'hardware finished at sample {k}')
                self._publish_diagnostics()   # the final counters, while the recorder records
            self._done_at = self._done_at or time.monotonic() + 0.3
            return
        if k == self._last and self._last_setpoint is not None:
            self._sp_pub.publish(self._last_setpoint)   # a hardware resend: the same answer
            return
        if k < self._last:
            return                      # an old sample: already answered
        if msg.sample_period_ns != self._period_ns:
            self.counts['period_mismatch'] += 1
            self._stop(msg, f'sample period {msg.sample_period_ns} ns, expected '
                            f'{self._period_ns} ns: set the same sample_rate_hz on both nodes')
            return
        if msg.status == EncoderSample.STATUS_FAULT and not self._stopped:
            self._stopped = f'hardware fault at sample {k}'
            self.get_logger().error(f'{self._stopped}: experiment stopped, zero output')
        gap = k - self._last if self._last >= 0 else 1
        self.counts['missing'] += max(gap - 1, 0)
        self._last = k
        self.counts['samples'] += 1
        self._last_stamp = msg.header.stamp
        if self._stopped:
            self._publish(msg, (0, 0), None, ControllerState.STATUS_STOPPED)
            return
        out = self._core.update(k, (msg.x_counts, msg.y_counts), gap)
        self.counts['saturated'] += bool(out.saturated[0] or out.saturated[1])
        self._phase, self._segment = out.phase, out.segment
        self._publish(msg, out.da, out, ControllerState.STATUS_OK)

    def _stop(self, msg: EncoderSample, reason: str) -> None:
        if not self._stopped:
            self._stopped = reason
            self.get_logger().error(f'{reason}: experiment stopped, zero output')
        self._publish(msg, (0, 0), None, ControllerState.STATUS_STOPPED)

    def _publish(self, msg: EncoderSample, da, out, status: int) -> None:
        k = int(msg.sample)
        stamp = msg.header.stamp
        self._last_setpoint = self._packer.pack(stamp.sec, stamp.nanosec, k + 1, int(da[0]),
                                                int(da[1]))
        self._sp_pub.publish(self._last_setpoint)
        st = ControllerState()
        st.header.stamp = stamp
        st.header.frame_id = self._frame
        st.sample = k
        st.mode = ControllerState.MODE_IDENTIFY
        st.status = status
        st.friction_model = 'none'
        if out is not None:
            st.position_measured = list(out.position_m)
            st.position_desired = list(out.reference_m)
            st.tracking_error = [out.reference_m[0] - out.position_m[0],
                                 out.reference_m[1] - out.position_m[1]]
            st.velocity_estimate = list(out.velocity_mps)
            st.force = list(out.force_n)
            st.saturated = list(out.saturated)
            st.phase = out.phase
            st.cycle = out.segment
        st.da_command = [int(da[0]), int(da[1])]
        self._state_pub.publish(st)

    def _on_watch(self) -> None:
        if self._done_at is not None and time.monotonic() >= self._done_at:
            self.done = True

    def _publish_diagnostics(self) -> None:
        c = self._core
        if self._stopped:
            level, message = DiagnosticStatus.ERROR, f'STOPPED, {self._stopped}'
        elif self._last < 0:
            level, message = DiagnosticStatus.OK, 'waiting'
        else:
            level, message = DiagnosticStatus.OK, 'running'
        values = dict(self.counts, sample=self._last, total_samples=c.total,
                      segment=f'{self._segment + 1}/{len(c.segments)}',
                      phase=PHASE_NAMES[self._phase], mode=self.EXPERIMENT)
        arr = DiagnosticArray()
        arr.header.stamp = self._last_stamp
        arr.status = [diagnostic_status('xytable_controller', self._frame, level, message, values)]
        self._diag_pub.publish(arr)

    def safe_stop(self) -> None:
        """Report the final counters."""
        try:
            self._publish_diagnostics()
        except Exception:  # noqa: BLE001 - context may already be shut down
            pass


class FrfNode(IdentifyNode):
    """The frequency-response experiment (frf_experiment): constant-velocity strokes with a
    multisine force added at the DA input, in the controller's place."""

    NODE_NAME = FRF_NODE
    EXPERIMENT = 'frequency response'

    @staticmethod
    def schema():
        return frf_schema()

    @staticmethod
    def make_core(params):
        from xytable_control.frf_experiment import FrfCore
        return FrfCore(frf_from_params(params))


def main(args=None) -> int:
    """Entry point of ``ros2 run xytable_control identify_node``."""
    return run_node(IdentifyNode, args)


def frf_main(args=None) -> int:
    """Entry point of ``ros2 run xytable_control frf_node``."""
    return run_node(FrfNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
