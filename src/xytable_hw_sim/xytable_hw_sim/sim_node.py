"""ROS 2 node emulating the XY-table rig at its hardware boundary.

Publishes ``table/encoder`` (EncoderSample, counts) at every sample instant, the emulator's
truth on ``table/truth``, /clock in lockstep mode and /diagnostics; subscribes to
``table/setpoint`` (AmplifierSetpoint, DA counts). The sample loop is the pure
:mod:`emulator` (physics in :mod:`plant`, setpoint latching and watchdog in :mod:`amplifier`,
start / pacing / end in xytable_contract.run_gate); this node converts, calls it and publishes.

Clock modes:

lockstep
    The emulator owns a simulated sample clock (on /clock). After encoder sample k it waits for
    the setpoint of k + 1, then integrates [t_k, t_(k+1)) with the setpoint of k: deterministic,
    as fast as the graph allows. A controller silent for ``lockstep_timeout_s`` (wall) trips
    the watchdog: zero current, latched fault, and the emulator runs on in real time.
realtime
    The wall-clock sample clock (:mod:`sample_clock`) defines the instants t_k = t_0 + k Ts; a
    timer phased to it wakes the node at each. Every instant produces its encoder sample, in
    order: when the host is late, the instants it missed are integrated with the setpoints
    latched for them and published late, and counted as overruns with their lateness. A
    setpoint counts as arrived at its DDS reception time, so the latch of instant k takes only
    setpoints received by t_k (late ones are applied at the next instant and counted).

The start (readiness, the commander's handshake, intruders) and pausing are :mod:`sim_watch`.
"""
from __future__ import annotations

import math
import time

from diagnostic_msgs.msg import DiagnosticArray
from std_msgs.msg import Bool, UInt64
from std_srvs.srv import Trigger
from xytable_common.qos import (CLOCK_QOS, DIAGNOSTICS_QOS, REALTIME_SETPOINT_QOS, RUN_END_QOS,
                                STREAM_QOS)
from xytable_contract.topics import (CLOCK_TOPIC, DIAGNOSTICS_TOPIC, ENCODER_TOPIC, PAUSED_TOPIC,
                                     RECORDER_PROGRESS_TOPIC, RUN_END_TOPIC, SETPOINT_TOPIC,
                                     TRUTH_TOPIC)
from xytable_contract.codes import HARDWARE_NODE
from xytable_contract.commander import CommanderGuard
from xytable_common.cdr import clock_cdr
from xytable_common.commander_watch import commander_handshake, setpoint_publishers
from xytable_common.managed import ManagedHardware, TransitionRefused
from xytable_contract.params import HARDWARE_PARAMS, sample_period_s
from xytable_contract.run_gate import RunGate
from xytable_common.hot_path import HotPath
from xytable_common.node_utils import (ConfigError, declare_schema, parse_subscriber_waits,
                                       EXIT_RUNTIME_FAULT, Throttle, publish_raw)
from xytable_common.runner import run_node
from xytable_msgs.msg import AmplifierSetpoint, EncoderSample, PlantTruth
from xytable_msgs.srv import Step
from rosgraph_msgs.msg import Clock

from xytable_hw_sim import conversions
from xytable_hw_sim.amplifier import AmplifierStage
from xytable_hw_sim.emulator import Emulator
from xytable_hw_sim.params import (EMULATOR_PARAMS, FAULT_PARAMS, obstacle, plant_params,
                                   rig_params, validate)
from xytable_hw_sim.plant import XYTablePlant
from xytable_hw_sim.sample_clock import warm_up
from xytable_hw_sim.sim_watch import SimWatch

class XYTableSimNode(SimWatch, ManagedHardware):
    """The hardware-emulation node (``ros2 run xytable_hw_sim sim_node``), managed: parameters
    declared at construction, checked and made the core by configure; activate enables it.

    A hardware kind built on this node (xytable_hw_replay) replaces the table behind the
    encoders: its own parameters (``extra_params``), its plant (``make_plant``) and whether that
    plant has a true state to publish on ``table/truth`` (``publishes_truth``)."""

    publishes_truth = True

    def extra_params(self) -> list:
        """The kind's own parameters, declared with the emulator's (xytable_contract.Param)."""
        return []

    def make_plant(self, rig, seed: int, initial, params: dict):
        """The table behind the amplifiers and encoders, from the checked parameters: the
        emulator's plant (Table 2, the rig's effects, the seeded torque ripple), the Appendix
        plant in kernels with engine compiled (fast_plant)."""
        if params['engine'] == 'compiled' and rig.appendix:
            from xytable_hw_sim.fast_plant import CompiledPlant     # numba
            return CompiledPlant(rig, seed, initial)
        return XYTablePlant(rig, seed, initial)

    def __init__(self) -> None:
        super().__init__(HARDWARE_NODE)
        self._failed = False                 # it could not start
        self.core: Emulator | None = None    # built by configure
        self.guard = CommanderGuard(SETPOINT_TOPIC)
        self._wall_offset_s = time.time() - time.monotonic()   # DDS stamps are system time
        self._warn_rejected = Throttle(1.0)
        self._unarmed = ''                   # why the commander handshake failed, if it did
        from rclpy.clock import Clock as RclClock, ClockType
        self._wall = RclClock(clock_type=ClockType.STEADY_TIME)
        self._p = self._declare()
        self._dt = sample_period_s(self._p['sample_rate_hz'])
        # The sample path (setpoints, the recorder's lockstep flow control, the real-time
        # sample instants) is served by a HotPath; the executor does the rest between samples.
        # Housekeeping (diagnostics, services) only right after an instant, with more than
        # 60 % of the period left before the next one.
        self.hot_path = HotPath(self, margin_s=0.6 * self._dt)
        warm_up()
        if self._p['autostart']:
            self.autostart()
        else:
            self.get_logger().info('unconfigured (autostart false): waiting for the lifecycle '
                                   f'transitions, e.g. ros2 lifecycle set /{HARDWARE_NODE} '
                                   'configure, then activate')

    @property
    def done(self) -> bool:
        return self.finalized or self._failed or (self.core is not None and self.core.done)

    @property
    def exit_code(self) -> int:
        """Non-zero when the run could not start or someone beside the commander commanded."""
        intruded = self.core is not None and self.core.intruded
        return EXIT_RUNTIME_FAULT if self._failed or intruded else 0

    # ----------------------------------------------------------------------------- set-up
    def _declare(self) -> dict:
        """Declare the schema (xytable_hw_sim.params): read-only, checked one by one here;
        configure checks them together."""
        p = declare_schema(self, [*HARDWARE_PARAMS, *EMULATOR_PARAMS, *FAULT_PARAMS,
                                  *rig_params(), *self.extra_params()])
        try:
            p.update(declare_schema(self, plant_params(p['table2_file'])))
        except (OSError, ValueError) as exc:
            raise ConfigError(f'parameter table2_file: {exc}') from None
        return p

    def configure_hw(self) -> str:
        """The parameters checked together, the emulator's core built, the node's topics,
        services and timers created."""
        self._build(self._p)
        self._connect()
        self.own(self.create_timer(0.02, self._on_poll, clock=self._wall))
        # /diagnostics every diagnostics_period_s: of the sample clock in lockstep (the same
        # reports, in number and content, however fast the run goes), of the wall in realtime
        self._diag_every = max(1, int(round(self._diag_period / self._dt)))
        if self._mode != 'lockstep':
            self.own(self.create_timer(self._diag_period, self._publish_diagnostics,
                                       clock=self._wall))
        return (f'{self._mode} emulator at {1.0 / self._dt:g} Hz, seed {self._seed}, ripple '
                f'{"on" if self._rig.ripple_enabled else "off"}, plant '
                f'{conversions.engine_said(self.core.plant)}')

    def activate_hw(self) -> str:
        """The amplifiers enabled; after a deactivate (a fault's reset) only through the
        commander handshake."""
        core = self.core
        handshake = ''
        if core.started and not core.finished:
            handshake = ' ' + commander_handshake(self, self.guard)
        done, said = core.activate()
        if not done:
            raise TransitionRefused(said)
        self._publish_held()
        if not core.started:
            return (f'{said}; waiting for {self._required} subscriber(s) on '
                    f'{ENCODER_TOPIC}')
        return said + handshake

    def deactivate_hw(self) -> str:
        done, said = self.core.deactivate()
        self._publish_held()
        return said

    def cleanup_hw(self) -> str:
        if self.core is not None and self._owned:      # connected: the final sample, zero
            self.core.safe_stop()
        self.core = None
        return 'emulator core and topics destroyed'

    def _build(self, p: dict) -> None:
        """The emulator's core from the checked parameters."""
        try:
            self._rig, init, travel = validate(p)
            plant = self.make_plant(self._rig, int(p['seed']), init, p)
        except ValueError as exc:
            raise ConfigError(f'{self.get_name()}: {exc}') from None
        self._mode, self._seed = p['clock_mode'], p['seed']
        self._required, self._commander_listens = p['required_subscribers'], p['commander_listens']
        self._extra_waits = parse_subscriber_waits(p['wait_for_subscribers'])
        self._diag_period = p['diagnostics_period_s']
        self._frame = p['frame_id']
        self._encoder_packer, self._truth_packer = conversions.packers(plant, self._frame)
        timeout = max(1, int(math.ceil(p['setpoint_timeout_s'] / self._dt)))
        gate = RunGate(max_samples=p['max_samples'], lag_limit=p['recorder_lag_limit'],
                       recorder_timeout_s=p['recorder_timeout_s'],
                       start_timeout_s=p['start_timeout_s'], created_s=time.monotonic())
        self.core = Emulator(
            plant=plant, travel=travel, amp=AmplifierStage(timeout_samples=timeout),
            mode=self._mode, dt=self._dt, gate=gate, lockstep_timeout_s=p['lockstep_timeout_s'],
            linger_s=p['finish_linger_s'], now=time.monotonic, wall_ns=time.time_ns,
            publish=self._publish_sample, diagnostics=self._publish_diagnostics, log=self._log,
            resend=self._resend_sample, held=self._on_held,
            pause_at=p['pause_at_sample'] if p['pause_at_sample'] >= 0 else None)
        if obstacle(p) is not None:
            self.core.set_obstacle(*obstacle(p))
        if p['start_paused']:
            done, why = self.core.pause()
            if not done:
                raise ConfigError(f'{self.get_name()}: parameter start_paused: {why}')

    def _connect(self) -> None:
        """Publishers, the sample path's subscriptions and deadline, the services."""
        qos = STREAM_QOS
        setpoint_qos = qos if self._mode == 'lockstep' else REALTIME_SETPOINT_QOS
        own = self.own
        self._enc_pub = own(self.create_publisher(EncoderSample, ENCODER_TOPIC, qos))
        self._truth_pub = (own(self.create_publisher(PlantTruth, TRUTH_TOPIC, qos))
                           if self.publishes_truth else None)
        self._clock_pub = own(self.create_publisher(Clock, CLOCK_TOPIC, CLOCK_QOS))
        self._diag_pub = own(self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC,
                                                   DIAGNOSTICS_QOS))
        core = self.core
        hot = self.hot_path
        own(hot.subscribe(AmplifierSetpoint, SETPOINT_TOPIC, self._on_setpoint, setpoint_qos,
                          raw=True, one=self._mode == 'lockstep'))  # realtime: all by t_k
        own(hot.subscribe(UInt64, RECORDER_PROGRESS_TOPIC,
                          lambda msg, _info: core.progress(int(msg.data)), qos))
        own(hot.subscribe(UInt64, RUN_END_TOPIC,
                          lambda msg, _info: core.run_end(int(msg.data)), RUN_END_QOS))
        hot.set_deadline(core.next_instant, core.tick)
        self._paused_pub = own(self.create_publisher(Bool, PAUSED_TOPIC, RUN_END_QOS))
        self._publish_held()
        own(self.create_service(Trigger, '~/pause', lambda _req, res: self._clock_service(
            res, *core.pause())))
        own(self.create_service(Trigger, '~/resume', lambda _req, res: self._clock_service(
            res, *core.resume())))
        own(self.create_service(Step, '~/step', self._on_step))

    # ------------------------------------------------------------------------ publishing
    def _publish_sample(self) -> None:
        core = self.core
        k, t_ns = core.k, core.t_ns(core.k)
        # The encoder first: it is what the controller waits for; clock and truth follow.
        publish_raw(self._enc_pub, self._encoder_packer.pack(core.plant, k, t_ns,
                                                             core.period_ns, core.status()))
        if core.lockstep:
            publish_raw(self._clock_pub, clock_cdr(t_ns))    # serialised here (cdr.clock_cdr)
        if self._truth_pub is not None:        # record-only, packed (conversions.TruthPacker)
            publish_raw(self._truth_pub,
                        self._truth_packer.pack(core.plant, core.last_step, k, t_ns))
        if core.mode == 'lockstep' and k and k % self._diag_every == 0 and not core.finished:
            self._publish_diagnostics()

    def _resend_sample(self) -> None:
        """Lockstep: the current encoder sample again (the controller answers a repeat with
        the setpoint it sent; clock and truth are not repeated)."""
        core = self.core
        self._enc_pub.publish(self._encoder_packer.pack(core.plant, core.k, core.t_ns(core.k),
                                                        core.period_ns, core.status()))

    def _on_setpoint(self, raw: bytes, info=None) -> None:
        try:
            sample, x_da, y_da = conversions.setpoint_from_cdr(raw)
        except ValueError as exc:            # never applied: the instant is missing
            self.get_logger().error(f'{SETPOINT_TOPIC}: {exc}; dropped',
                                    throttle_duration_sec=5.0)
            return
        if self.core.started:
            intrusion = self.guard.check_message(
                info.get('publication_sequence_number') if info else None,
                lambda: setpoint_publishers(self))
            if intrusion:                    # never applied
                self.core.intrusion(intrusion)
                return
        rejected = self.core.setpoint(sample, x_da, y_da, self._arrival_s(info))
        if rejected and self._warn_rejected():
            self.get_logger().warn(f'setpoint for sample {sample} rejected ({rejected}) '
                                   f'at sample {self.core.k}')

    def _arrival_s(self, info) -> float:
        """When a message reached this host (DDS reception time), on time.monotonic()'s scale."""
        received = info.get('received_timestamp') if info else None
        now = time.monotonic()
        if not received:
            return now
        return min(now, received * 1e-9 - self._wall_offset_s)

    def safe_stop(self) -> None:
        """Zero current on every way out; report the final counters."""
        if self.core is None:
            return
        try:
            self.core.safe_stop()
        except Exception:  # noqa: BLE001 - context may already be shut down
            self.core.amp.applied = (0, 0)


def main(args=None) -> int:
    """Entry point of ``ros2 run xytable_hw_sim sim_node``."""
    return run_node(XYTableSimNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
