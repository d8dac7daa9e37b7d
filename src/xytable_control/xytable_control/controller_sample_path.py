"""The controller node's sample-path wiring (a mixin of
:class:`controller_node.ControllerNode`): its publishers, the HotPath that serves the encoder
and reference subscriptions without the executor, the encoder subscription made once the
first reference chunk is in, and the decoding of the encoder's CDR as it is taken."""
from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import TransitionEvent
from std_msgs.msg import Bool, UInt64
from xytable_common.qos import (DIAGNOSTICS_QOS, REALTIME_ENCODER_QOS, REFERENCE_QOS, RUN_END_QOS,
                                STREAM_QOS)
from xytable_contract.topics import (CONTROLLER_STATE_TOPIC, DIAGNOSTICS_TOPIC, ENCODER_TOPIC,
                                     HARDWARE_TRANSITION_TOPIC, PAUSED_TOPIC,
                                     REFERENCE_REQUEST_TOPIC, REFERENCE_TOPIC, RUN_END_TOPIC,
                                     SETPOINT_TOPIC)
from xytable_common.hot_path import HOUSEKEEPING_S, HotPath
from xytable_common.node_utils import publish_raw
from xytable_msgs.msg import AmplifierSetpoint, ControllerState, EncoderSample, ReferenceChunk

from xytable_contract.codes import ENCODER_OK
from xytable_control import conversions
from xytable_control.compiled import CompiledController, NOT_NOMINAL, STEPPED


WATCH_PERIOD_S = 0.01    # the watch's period [s]
STATE_BATCH_S = 0.01     # realtime: the record-only state goes out in batches this long [s]


class ControllerSamplePath:
    """Publishers and sample-path subscriptions; the encoder's take and decode."""

    def _connect(self, clock_mode: str) -> None:
        """Publishers and the sample path's subscriptions (the reference first, so that a
        chunk taken in the same wait as an encoder sample is in before the sample is acted
        on); the executor serves timers, parameters and services between samples."""
        qos = STREAM_QOS
        encoder_qos = (REALTIME_ENCODER_QOS if clock_mode == 'realtime'
                       else qos)
        self._sp_pub = self.create_publisher(AmplifierSetpoint, SETPOINT_TOPIC, qos)
        self._req_pub = self.create_publisher(UInt64, REFERENCE_REQUEST_TOPIC, qos)
        # the run's length, to the hardware (it finishes there: the contract's run end)
        self._end_pub = self.create_publisher(UInt64, RUN_END_TOPIC, RUN_END_QOS)
        self._state_pub = self.create_publisher(ControllerState, CONTROLLER_STATE_TOPIC, qos)
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC,
                                               DIAGNOSTICS_QOS)
        dt = self._cfg.sample_period_s
        # the executor's housekeeping (parameters, services, the 1 s diagnostics) every
        # 50 ms: each pass rebuilds its wait set from every entity of the node
        self.hot_path = HotPath(self, housekeeping_s=HOUSEKEEPING_S, margin_s=0.5 * dt)
        # the watch (reference waits, hardware silence, the end) at 100 Hz, on the sample
        # path's loop (controller_watch.py)
        self.hot_path.every(WATCH_PERIOD_S, self._on_watch)
        if clock_mode == 'realtime':
            # the executor's housekeeping (timers, parameters: ~0.4 ms at 1 kHz here) right
            # after a sample is answered, never across the next sample's arrival
            self.hot_path.set_deadline(
                lambda: None if self._last_rx is None else self._last_rx + dt, None)
        self.hot_path.subscribe(ReferenceChunk, REFERENCE_TOPIC,
                                lambda raw, _info: self._on_reference(raw),
                                REFERENCE_QOS, raw=True)
        self._encoder_qos, self._realtime = encoder_qos, clock_mode == 'realtime'
        # realtime: the nominal samples' states in batches (_publish_state); lockstep: each
        self._state_batch = max(1, round(STATE_BATCH_S / dt)) if self._realtime else 1
        self._states: list[bytes] = []
        self._states_since = 0.0
        # a lockstep hardware paused (~/pause, ~/step) is silent, not lost
        self._hw_paused = False
        self.create_subscription(Bool, PAUSED_TOPIC, self._on_paused,
                                 RUN_END_QOS)
        # the managed hardware's transitions: one that leaves 'active' held zero current
        self.create_subscription(TransitionEvent, HARDWARE_TRANSITION_TOPIC,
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
        handler = (lambda taken: self._on_taken(taken)) if self._realtime else self._on_one_taken
        self._encoder_sub = self.hot_path.subscribe(EncoderSample, ENCODER_TOPIC,
                                                    handler, self._encoder_qos, raw=True,
                                                    batch=self._realtime,
                                                    one=not self._realtime)
        self.get_logger().info(f'reference in (the first {len(self._refs)} of '
                               f'{self._refs.total} samples): subscribed to '
                               f'{ENCODER_TOPIC}')

    def _on_taken(self, taken: list) -> None:
        """Encoder messages as taken from DDS (their handling time starts here)."""
        if len(taken) == 1:
            self._on_one_taken(*taken[0])
            return
        self._taken_ns = time.perf_counter_ns()
        try:
            self._on_burst(self._decoded(taken))
        finally:          # a setpoint sent later (a sample that waited) is not this take's
            self._taken_ns = 0

    def _on_one_taken(self, raw: bytes, info) -> None:
        """One encoder message as taken (lockstep's handler; realtime's in a take of one)."""
        self._taken_ns = time.perf_counter_ns()
        try:
            if self._nominal is None or not self._nominal_open() \
                    or not self._nominal_sample(raw, info):
                self._on_burst(self._decoded([(raw, info)]))
        finally:          # a setpoint sent later (a sample that waited) is not this take's
            self._taken_ns = 0

    def _nominal_path(self):
        """The compiled engine's nominal sample (fast_sample.NominalPath, its kernel compiled
        or loaded now), None for the python engine, which takes the general path only."""
        if not isinstance(self._core, CompiledController):
            return None
        from xytable_control.fast_sample import NominalPath    # numba: the compiled engine
        return NominalPath(self._core, self._frame, self._refs.horizon)

    def _nominal_open(self) -> bool:
        """Nothing of the node's own state keeps the next sample off the compiled nominal
        sample (its kernel checks the sample itself)."""
        return not (self._hw_lost or self._pending is not None or self._live.pending
                    or self._safety.trip or self._rejoin_pending
                    or self._rejoin.active(self._gate.last + 1))

    def _nominal_sample(self, raw: bytes, info) -> bool:
        """The compiled engine's nominal sample (sample_kernel.py): the kernel decodes,
        checks, steps and packs the setpoint, which goes out first; then the general path's
        bookkeeping of the same sample (_on_burst, InputGate.decide, _act). False: not
        nominal, nothing done."""
        now, wall_ns = time.monotonic(), time.time_ns()
        t0 = time.perf_counter_ns()
        code = self._nominal.run(raw, self._gate.last, self._period_ns, self._safety)
        t1 = time.perf_counter_ns()
        if code == NOT_NOMINAL:
            return False
        if code == STEPPED:
            self._send(self._nominal.setpoint_cdr())
        self._update_times.note(t1 - t0)     # the kernel's call: decode, checks, law, pack
        self.counts['nominal_samples'] += 1
        k, sec, nanosec, cx, cy = self._nominal.res.tolist()
        self._last_rx = now
        received = info.get('received_timestamp') if info else None
        self._arrivals.note(k, now, (wall_ns - received) * 1e-9 if received else None)
        d = self._gate.stepped(k)
        self._last_stamp = stamp = conversions.Stamp(sec, nanosec)
        ref_now = self._refs.take(k)
        if code == STEPPED:
            self._nominal_state(k, stamp, ref_now)
        else:          # the general path's hold (non-finite result)
            self._conclude(k, ENCODER_OK, stamp, d, (cx, cy), self._core.kernel_output(False),
                           ref_now)
        horizon = self._refs.request(k)
        if horizon is not None:
            self._req_pub.publish(UInt64(data=horizon))
        return True

    def _nominal_state(self, k: int, stamp, ref_now) -> None:
        """A nominal sample's record after its setpoint (ControllerNode._publish_output's,
        with the adaptation and the state's CDR in the kernel: sample_kernel.nominal_state)."""
        state, saturated = self._nominal.state_cdr()
        if saturated:
            self.counts['saturated'] += 1
        self._publish_state(state, batch=True)
        self._sample_streams(k, stamp, ref_now, self._nominal.standard_values)

    def _sample_streams(self, k: int, stamp, ref_now, standard_values) -> None:
        """After a sample's state: the standard topics when due (``standard_values()``: the
        measured position, velocity estimate and DA per axis) and lockstep's diagnostics."""
        if self._standard.due(k):
            self._standard.publish(stamp.sec * 1_000_000_000 + stamp.nanosec, *standard_values(),
                                   None if ref_now is None else ref_now[0])
        if self._lockstep and k and k % self._diag_every == 0:
            self._publish_diagnostics()

    def _publish_state(self, data: bytes, batch: bool = False) -> None:
        """The record-only ControllerState, in sample order. In realtime a nominal sample's
        is held for a batch of STATE_BATCH_S: each publication to another process costs the
        writer a wake-up of the reader's thread (20-40 us of this thread here, a third of a
        1 kHz sample's CPU), a batch about one. Any other sample's, a stop and the watch
        (at STATE_BATCH_S) send what is held."""
        self._states.append(data)
        if not batch or len(self._states) >= self._state_batch:
            self.flush_states()
        elif len(self._states) == 1:       # a batch begins: the watch sends it by its age
            self._states_since = time.monotonic()

    def flush_states(self) -> None:
        """Publish the states held for a batch."""
        for data in self._states:
            publish_raw(self._state_pub, data)
        self._states.clear()

    def _decoded(self, taken: list) -> list:
        """[(raw, info)] -> [(EncoderView, info)]; what does not decode is counted, logged
        and dropped (it never reaches the loop)."""
        out = []
        for raw, info in taken:
            try:
                out.append((conversions.encoder_from_cdr(raw), info))
            except ValueError as exc:
                self._gate.counts['malformed'] += 1
                self.get_logger().error(f'{ENCODER_TOPIC}: {exc}; dropped',
                                        throttle_duration_sec=5.0)
        return out
