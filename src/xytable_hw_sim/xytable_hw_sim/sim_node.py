"""ROS 2 node emulating the XY-table rig at its hardware boundary.

Publishes ``table/encoder`` (EncoderSample, counts) at every sample instant, the emulator's
truth on ``table/truth``, /clock in lockstep mode and /diagnostics; subscribes to
``table/setpoint`` (AmplifierSetpoint, DA counts). The physics is in :mod:`plant`, the
setpoint latching and watchdog in :mod:`amplifier`; this node only converts and times.

Clock modes:

lockstep
    The emulator owns a simulated sample clock and publishes it on /clock. After publishing
    encoder sample k it waits for the setpoint of sample k + 1, then integrates [t_k, t_(k+1))
    with the setpoint of sample k. Deterministic and as fast as the graph allows. A controller
    that stays silent for ``lockstep_timeout_s`` (wall clock) trips the watchdog: zero current,
    latched fault, and the emulator then runs on in real time so the coast-down is recorded.
realtime
    The wall-clock sample clock (:mod:`sample_clock`) defines the instants t_k = t_0 + k Ts; a
    timer phased to it wakes the node at each. Every instant produces its encoder sample, in
    order: when the host is late, the instants it missed are integrated with the setpoints
    latched for them and published late, and counted as overruns with their lateness. A
    setpoint counts as arrived at its DDS reception time, so the latch of instant k takes only
    setpoints received by t_k (late ones are applied at the next instant and counted).
"""
from __future__ import annotations

from array import array
import math
import time


from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from std_msgs.msg import UInt64
from std_srvs.srv import Trigger
from xytable_common import contract
from xytable_contract.topics import run_end_reason, run_length
from xytable_contract.codes import HARDWARE_NODE, HARDWARE_STATUS
from xytable_contract.params import HARDWARE_PARAMS
from xytable_common.node_utils import (ConfigError, declare_schema, HotPath, diagnostic_status,
                                       parse_subscriber_waits, EXIT_RUNTIME_FAULT, run_node,
                                       Throttle)
from xytable_msgs.msg import AmplifierSetpoint, EncoderSample, PlantTruth
from rosgraph_msgs.msg import Clock

from xytable_hw_sim import conversions
from xytable_hw_sim.amplifier import AmplifierStage
from xytable_hw_sim.params import EMULATOR_PARAMS, plant_params, validate
from xytable_hw_sim.plant import XYTablePlant
from xytable_hw_sim.sample_clock import SampleClock, warm_up
from xytable_hw_sim.status import hardware_status, timing_stats

# Periodic diagnostics summarise the newest samples only: their percentiles cost about 0.5 ms
# over 5000 samples, 0.15 ms over 1000, and run between two samples. The final report at the
# end of the run covers all of them.
STATS_WINDOW = 1000


class XYTableSimNode(Node):
    """The hardware-emulation node (``ros2 run xytable_hw_sim sim_node``)."""

    def __init__(self) -> None:
        super().__init__(HARDWARE_NODE)
        self.done = False
        self.exit_code = 0
        self._declare_and_build()
        self._init_state()
        self._connect()
        self._poll = self.create_timer(0.02, self._on_poll, clock=self._wall)
        self.create_timer(self._diag_period, self._publish_diagnostics, clock=self._wall)
        warm_up()
        self.get_logger().info(
            f'{self._mode} emulator at {1.0 / self._dt:g} Hz, seed {self._seed}, ripple '
            f'{"on" if self._rig.ripple_enabled else "off"}; waiting for '
            f'{self._required} subscriber(s) on {contract.ENCODER_TOPIC}')

    # ----------------------------------------------------------------------------- set-up
    def _connect(self) -> None:
        """Publishers, the sample path's subscriptions and deadline, the rearm service."""
        qos = contract.STREAM_QOS
        setpoint_qos = qos if self._mode == 'lockstep' else contract.REALTIME_SETPOINT_QOS
        self._enc_pub = self.create_publisher(EncoderSample, contract.ENCODER_TOPIC, qos)
        self._truth_pub = self.create_publisher(PlantTruth, contract.TRUTH_TOPIC, qos)
        self._clock_pub = self.create_publisher(Clock, contract.CLOCK_TOPIC, contract.CLOCK_QOS)
        self._diag_pub = self.create_publisher(DiagnosticArray, contract.DIAGNOSTICS_TOPIC,
                                               contract.DIAGNOSTICS_QOS)
        # The sample path (setpoints, the recorder's lockstep flow control, the real-time
        # sample instants) is served by a HotPath; the executor does the rest between samples.
        # Housekeeping (diagnostics, services) only right after an instant, with more than
        # 60 % of the period left before the next one.
        self.hot_path = HotPath(self, margin_s=0.6 * self._dt)
        self.hot_path.subscribe(AmplifierSetpoint, contract.SETPOINT_TOPIC, self._on_setpoint,
                                setpoint_qos)
        self.hot_path.subscribe(UInt64, contract.RECORDER_PROGRESS_TOPIC,
                                lambda msg, _info: self._on_progress(msg), qos)
        self.hot_path.subscribe(UInt64, contract.RUN_END_TOPIC,
                                lambda msg, _info: self._on_run_end(msg), contract.RUN_END_QOS)
        self.hot_path.set_deadline(self._next_instant, self._on_sample_tick)
        self.create_service(Trigger, '~/rearm', self._on_rearm)

    def _init_state(self) -> None:
        """The run's state before the first sample."""
        self._recorded = -1               # last sample the recorder reported as written
        self._clock = SampleClock(self._dt)     # realtime sampling and the coast-down
        self._tick_times = array('d')        # wall time of each sample-timer callback [s]
        self._pub_times: dict[int, float] = {}   # lockstep: wall time sample k was published
        self._latencies = array('d')         # t_k (realtime) or publication (lockstep) of
        #                                      sample k -> arrival of setpoint k+1 [s]
        self._wall_offset_s = time.time() - time.monotonic()   # DDS stamps are system time
        self._answered = False            # lockstep: the setpoint of k + 1 is in
        self._recorder_wait_since = None
        self._k = 0                       # last sample instant published
        self._started = False
        self._finished = False
        self._wait_since = time.monotonic()
        self._created = self._wait_since
        self._ready_since = None
        self._finish_deadline = None
        self._recorder_deadline = None
        self._epoch_ns = 0
        self._last_send = 0.0
        self._free_running = False        # lockstep after a watchdog trip: real-time pacing
        self._last_rec = None
        self._warn_rejected = Throttle(1.0)

    def _declare_and_build(self) -> None:
        """Declare the schema (xytable_hw_sim.params), check it, build plant and amplifiers."""
        from rclpy.clock import Clock as RclClock, ClockType
        self._wall = RclClock(clock_type=ClockType.STEADY_TIME)
        p = declare_schema(self, [*HARDWARE_PARAMS, *EMULATOR_PARAMS])
        try:
            p.update(declare_schema(self, plant_params(p['table2_file'])))
        except (OSError, ValueError) as exc:
            raise ConfigError(f'parameter table2_file: {exc}') from None
        try:
            self._rig, init, self._travel = validate(p)
            self._plant = XYTablePlant(self._rig, int(p['seed']), init)
        except ValueError as exc:
            raise ConfigError(f'{self.get_name()}: {exc}') from None
        self._mode = p['clock_mode']
        self._dt = 1.0 / p['sample_rate_hz']
        self._period_ns = int(round(1e9 / p['sample_rate_hz']))
        self._seed = p['seed']
        self._cap = p['max_samples']
        self._max_samples = self._cap     # the sample to finish at (0: none yet)
        self._lockstep_timeout = p['lockstep_timeout_s']
        self._required = p['required_subscribers']
        self._extra_waits = parse_subscriber_waits(p['wait_for_subscribers'])
        self._start_timeout = p['start_timeout_s']
        self._finish_linger = p['finish_linger_s']
        self._lag_limit = p['recorder_lag_limit']
        self._recorder_timeout = p['recorder_timeout_s']
        self._diag_period = p['diagnostics_period_s']
        self._frame = p['frame_id']
        self._truth_packer = conversions.TruthPacker(self._frame)
        self._encoder_packer = conversions.EncoderPacker(self._frame)
        timeout_s = p['setpoint_timeout_s']
        self._amp = AmplifierStage(timeout_samples=max(1, int(math.ceil(timeout_s / self._dt))))

    # ------------------------------------------------------------------------ publishing
    def _t_ns(self, k: int) -> int:
        return self._epoch_ns + k * self._period_ns

    def _status(self) -> int:
        if self._finished:
            return EncoderSample.STATUS_FINISHED
        return EncoderSample.STATUS_FAULT if self._amp.fault else EncoderSample.STATUS_OK

    def _publish_sample(self) -> None:
        k = self._k
        t_ns = self._t_ns(k)
        # The encoder first: it is what the controller waits for; clock and truth follow.
        if self._mode == 'lockstep':
            self._pub_times[k] = time.monotonic()
        self._enc_pub.publish(self._encoder_packer.pack(self._plant, k, t_ns, self._period_ns,
                                                        self._status()))
        if self._mode == 'lockstep':
            self._clock_pub.publish(conversions.clock_msg(t_ns))
        # record-only stream: packed to CDR directly (conversions.TruthPacker)
        self._truth_pub.publish(self._truth_packer.pack(self._plant, self._last_rec, k, t_ns))
        self._last_send = time.monotonic()

    def _advance(self) -> None:
        """Latch the setpoint of instant k, integrate [t_k, t_(k+1)), publish sample k+1."""
        ux, uy = self._amp.latch(self._k)
        self._last_rec = self._plant.step(ux, uy)
        self._end_stops()
        self._k += 1
        if self._max_samples and self._k >= self._max_samples:
            self._finish(self._end_reason())
            return
        self._publish_sample()
        self._wait_since = time.monotonic()

    def _end_stops(self) -> None:
        """The hardware travel limit: an axis on an end stop trips the amplifiers."""
        hits = self._plant.hit_end_stops(self._travel)
        if hits and not self._amp.fault:
            self._amp.trip('travel limit: ' + '; '.join(hits))
            self.get_logger().error(f'{self._amp.fault_reason}; zero current, fault latched')

    def _finish(self, why: str) -> None:
        # Zero current, tell every subscriber, and stay up a moment so that the last messages
        # are delivered (a process that exits at once can drop them).
        self._finished = True
        self._amp.applied = (0, 0)
        self._publish_sample()
        self._publish_diagnostics()
        self.get_logger().info(f'finished after {self._k} samples ({why})')
        self._finish_deadline = time.monotonic() + self._finish_linger
        # A recorder that reports progress gets the whole run: the hardware stays until it
        # has written the FINISHED sample (bounded), so no sample is lost with its writer.
        self._recorder_deadline = (time.monotonic() + min(self._recorder_timeout, 10.0)
                                   if self._recorded >= 0 else None)

    # ------------------------------------------------------------------------- callbacks
    def _on_poll(self) -> None:
        now = time.monotonic()
        if self._finish_deadline is not None:
            self._poll_end(now)
        elif not self._started:
            self._poll_start(now)
        elif self._mode == 'lockstep' and not self._free_running and not self._finished:
            self._poll_lockstep(now)

    def _poll_end(self, now: float) -> None:
        """After the last sample: stay until the recorder has it (bounded), then end."""
        waiting = (self._recorder_deadline is not None and self._recorded < self._k
                   and now < self._recorder_deadline)
        if now >= self._finish_deadline and not waiting:
            if self._recorder_deadline is not None and self._recorded < self._k:
                self.get_logger().error(
                    f'recorder reported sample {self._recorded} of {self._k} at the end; '
                    'stopping anyway (its bag may lack the tail)')
            self._publish_sample()   # a second FINISHED sample for late subscribers
            self.done = True

    def _graph_ready(self, subs: int) -> bool:
        """Both modes: the controller's setpoint publisher is matched (a realtime run must not
        lose its first setpoints to discovery), every wait_for_subscribers entry is, and with
        a recorder_lag_limit the recorder has said it is ready (nothing of the run is lost at
        its start)."""
        return subs >= self._required and (
            self._required == 0 or self.count_publishers(contract.SETPOINT_TOPIC) > 0) and all(
            self.count_subscribers(t) >= c for t, c in self._extra_waits) and (
            not self._lag_limit or self._recorded >= 0)

    def _poll_start(self, now: float) -> None:
        """Start sampling once the graph is connected (0.3 s after, so that the reverse
        matches complete too); give up after start_timeout_s."""
        subs = self._enc_pub.get_subscription_count()
        if self._graph_ready(subs):
            if self._ready_since is None:
                self._ready_since = now
            if now - self._ready_since > 0.3:
                self._start()
            return
        self._ready_since = None
        self.get_logger().info(
            f'waiting: {subs}/{self._required} subscribers on {contract.ENCODER_TOPIC}, '
            f'{self.count_publishers(contract.SETPOINT_TOPIC)} setpoint publisher(s), '
            + ', '.join(f'{t} {self.count_subscribers(t)}/{c}' for t, c in self._extra_waits)
            + ('' if not self._lag_limit or self._recorded >= 0 else ', recorder not ready'),
            throttle_duration_sec=0.5)
        if now - self._created > self._start_timeout:
            self.get_logger().error(
                f'only {subs} of {self._required} subscribers on {contract.ENCODER_TOPIC} after '
                f'{self._start_timeout} s; is the controller running?')
            self.exit_code = EXIT_RUNTIME_FAULT
            self.done = True

    def _poll_lockstep(self, now: float) -> None:
        """Lockstep: the sample-0 handshake, a silent recorder, the controller's watchdog."""
        if self._k == 0 and now - self._last_send > 0.2:
            self._publish_sample()   # handshake: repeat sample 0 until the controller answers
        if self._recorder_wait_since is not None:
            if now - self._recorder_wait_since > self._recorder_timeout:
                self.get_logger().error(
                    f'recorder silent for {self._recorder_timeout} s at sample {self._k} '
                    '(recorder_lag_limit); continuing without waiting for it')
                self._lag_limit = 0
                self._try_advance()
            return                     # the controller has answered: not a watchdog case
        if now - self._wait_since > self._lockstep_timeout:
            self._amp.trip(f'controller silent for {now - self._wait_since:.2f} s at sample '
                           f'{self._k} (lockstep_timeout_s = {self._lockstep_timeout})')
            self.get_logger().error(f'watchdog: {self._amp.fault_reason}; zero current, fault latched')
            self._publish_diagnostics()
            self._start_clock(self._k)
            self._free_running = True

    def _start(self) -> None:
        self._started = True
        self._epoch_ns = 0 if self._mode == 'lockstep' else time.time_ns()
        self._wait_since = time.monotonic()
        if self._mode == 'realtime':
            self._start_clock(0)
        self._publish_sample()
        if self._mode == 'realtime':
            self._amp.latch(0, self._clock.time_of(0))
        self.get_logger().info('sampling started')

    def _start_clock(self, instant: int) -> None:
        """Instant ``instant`` is now: real-time sampling (or the coast-down) starts."""
        self._wall_offset_s = time.time() - time.monotonic()
        self._clock.start(time.monotonic(), instant)

    def _next_instant(self) -> float | None:
        """The HotPath's deadline: the next sample instant while sampling in real time."""
        if not self._started or self._finished or (self._mode == 'lockstep'
                                                   and not self._free_running):
            return None
        return self._clock.next_deadline()

    def _on_sample_tick(self) -> None:
        """Real-time sampling (the HotPath's deadline): every instant t_n that has passed,
        oldest first.

        Integrate [t_(n-1), t_n) with the setpoint latched at t_(n-1), publish encoder sample n,
        then latch the setpoint that applies from t_n: the newest that had arrived by t_n (one
        that arrives later is applied from the next instant and counted late). Instants the
        host missed are integrated, published and latched the same way, late (overruns).
        """
        if self._finished or not self._started or (self._mode == 'lockstep'
                                                    and not self._free_running):
            return
        now = time.monotonic()
        self._tick_times.append(now)
        for n in self._clock.due(now):
            self._last_rec = self._plant.step(*self._amp.applied)
            self._end_stops()
            self._k = n
            if self._max_samples and n >= self._max_samples:
                self._finish(self._end_reason())
                return
            self._publish_sample()
            self._amp.latch(n, self._clock.time_of(n))

    def _on_setpoint(self, msg: AmplifierSetpoint, info=None) -> None:
        if not self._started or self._finished:
            return
        arrival = self._arrival_s(info)
        sample = int(msg.sample)
        if self._mode == 'lockstep' and not self._free_running:
            sent = self._pub_times.pop(sample - 1, None)
            if sent is not None:
                self._latencies.append(arrival - sent)
                if len(self._pub_times) > 1000:
                    self._pub_times = {k: v for k, v in self._pub_times.items() if k > self._k - 100}
        elif 1 <= sample <= self._k + 1:
            self._latencies.append(arrival - self._clock.time_of(sample - 1))
        verdict = self._amp.offer(sample, int(msg.x_da), int(msg.y_da), self._k, arrival)
        lockstep = self._mode == 'lockstep' and not self._free_running
        if verdict == 'faulted' and lockstep and msg.sample == self._k + 1:
            # a latched fault (e.g. an end stop) with the controller still answering: lockstep
            # goes on, deterministically, at zero current (the coast-down is recorded)
            self._answered = True
            self._try_advance()
            return
        if verdict != 'accepted':
            if self._warn_rejected():
                self.get_logger().warn(f'setpoint for sample {msg.sample} rejected ({verdict}) '
                                       f'at sample {self._k}')
            return
        if self._mode == 'lockstep' and not self._free_running and msg.sample == self._k + 1:
            self._answered = True
            self._try_advance()

    def _try_advance(self) -> None:
        """Lockstep: step once the controller answered and the recorder keeps up."""
        if not self._answered or self._finished:
            return
        if self._lag_limit and self._k - self._recorded > self._lag_limit:
            if self._recorder_wait_since is None:
                self._recorder_wait_since = time.monotonic()
            return
        self._recorder_wait_since = None
        self._answered = False
        self._advance()

    def _on_run_end(self, msg: UInt64) -> None:
        """The controller said the run's length (the contract's run end)."""
        end = run_length(self._cap, int(msg.data))
        if end == self._max_samples:
            return
        self._max_samples = end
        self.get_logger().info(f'the run ends at sample {end} ({self._end_reason()})')
        if self._started and not self._finished and self._k >= end:
            self._finish(self._end_reason())

    def _end_reason(self) -> str:
        return run_end_reason(self._max_samples, self._cap)

    def _on_progress(self, msg: UInt64) -> None:
        self._recorded = max(self._recorded, int(msg.data))
        self._try_advance()

    def _arrival_s(self, info) -> float:
        """When a message reached this host (DDS reception time), on time.monotonic()'s scale."""
        received = info.get('received_timestamp') if info else None
        now = time.monotonic()
        if not received:
            return now
        return min(now, received * 1e-9 - self._wall_offset_s)

    def _on_rearm(self, request, response):
        self._amp.rearm(self._k)
        if self._free_running and self._mode == 'lockstep':
            self._free_running = False
            self._wait_since = time.monotonic()
            self._publish_sample()
        response.success = True
        response.message = f're-armed at sample {self._k}'
        self.get_logger().info(response.message)
        return response

    def _publish_diagnostics(self, final: bool = False) -> None:
        level, message, values = hardware_status(
            self._amp, self._clock, self._plant, sample=self._k, max_samples=self._max_samples,
            mode=self._mode, dt=self._dt, started=self._started, finished=self._finished)
        values.update(timing_stats(self._tick_times, self._clock, self._latencies, self._dt,
                                   None if final or self._finished else STATS_WINDOW))
        values['cpu_s'] = f'{time.process_time():.3f}'
        arr = DiagnosticArray()
        arr.header.stamp = conversions.stamp(self._t_ns(self._k))   # the sample clock
        arr.status = [diagnostic_status(HARDWARE_STATUS, self._frame, level, message, values)]
        self._diag_pub.publish(arr)

    def safe_stop(self) -> None:
        """Zero current on every way out; report the final counters."""
        self._amp.applied = (0, 0)
        if not self._finished:
            self._finished = True
            try:
                if self._started:
                    self._publish_sample()
                self._publish_diagnostics()
            except Exception:  # noqa: BLE001 - context may already be shut down
                pass


def main(args=None) -> int:
    """Entry point of ``ros2 run xytable_hw_sim sim_node``."""
    return run_node(XYTableSimNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
