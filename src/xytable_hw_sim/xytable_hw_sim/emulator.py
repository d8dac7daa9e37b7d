"""The emulator's sample loop as a pure state machine (no rclpy; the time comes from a clock
function passed in): the plant, the amplifiers, the sample clock and the run protocol
(xytable_contract.run_gate), driven by the node's callbacks. The node (:mod:`sim_node`)
converts messages, calls this and publishes what it is told to.

Clock modes (see :mod:`sim_node` for the user's view):

lockstep
    After sample k is out, the setpoint of sample k + 1 steps the plant over [t_k, t_(k+1))
    with the setpoint of sample k. A controller silent for ``lockstep_timeout_s`` trips the
    watchdog: zero current, latched fault, and the emulator runs on in real time (free running)
    so the coast-down is recorded.
realtime
    Every instant t_k = t_0 + k Ts of the wall-clock sample clock produces sample k, in order;
    instants the host missed are integrated with the setpoints latched for them and published
    late (overruns). A setpoint is latched at instant k only if it arrived by t_k.

Run control from outside the sample path (pause and step, the lifecycle, an intruder, the
periodic poll) is :mod:`emulator_control`.
"""
from __future__ import annotations

from array import array
from typing import Callable

from xytable_contract.codes import ENCODER_FAULT, ENCODER_FINISHED, ENCODER_OK
from xytable_contract.run_gate import RunGate
from xytable_hw_sim.amplifier import AmplifierStage
from xytable_hw_sim.emulator_control import HANDSHAKE_REPEAT_S, RESEND_S, EmulatorControl
from xytable_hw_sim.plant import XYTablePlant
from xytable_hw_sim.sample_clock import SampleClock
from xytable_hw_sim.status import hardware_status, timing_stats


class Emulator(EmulatorControl):
    """One run of the emulated rig.

    ``now()`` is the sample loop's clock [s] (time.monotonic), ``wall_ns()`` the wall clock
    that stamps a realtime run (time.time_ns). ``publish()`` is called for every encoder
    sample to send (the node reads ``k``, ``t_ns(k)``, ``status()``, ``plant`` and
    ``last_step``; it may :meth:`deactivate`, and sampling stops there), ``diagnostics()`` when
    a report is due at once (a fault, the end), ``log(level, text)`` with level 'info' |
    'warn' | 'error'. ``resend_s`` and ``handshake_s``: how long a lockstep sample waits for
    its setpoint before it is sent again (later samples, sample 0) [s].
    """

    def __init__(self, *, plant: XYTablePlant, travel, amp: AmplifierStage, mode: str, dt: float,
                 gate: RunGate, lockstep_timeout_s: float, linger_s: float,
                 now: Callable[[], float], wall_ns: Callable[[], int], publish: Callable[[], None],
                 diagnostics: Callable[[], None], log: Callable[[str, str], None],
                 resend: Callable[[], None] | None = None, resend_s: float = RESEND_S,
                 handshake_s: float = HANDSHAKE_REPEAT_S, pause_at: int | None = None,
                 held: Callable[[], None] | None = None) -> None:
        self.plant, self.travel, self.amp, self.mode, self.dt = plant, travel, amp, mode, dt
        self.period_ns = int(round(1e9 * dt))
        self.gate = gate
        self.lockstep_timeout_s = lockstep_timeout_s
        self.linger_s = linger_s
        self._now, self._wall_ns = now, wall_ns
        self._publish, self._diagnostics, self._log = publish, diagnostics, log
        self._resend = resend or publish      # the encoder sample alone, again
        self.pause_at = pause_at              # lockstep: hold once this sample is out
        self._held = held or (lambda: None)   # the clock now holds (the node says so)
        self.resend_s, self.handshake_s = resend_s, handshake_s
        self.clock = SampleClock(dt)          # realtime sampling and the coast-down
        self.tick_times = array('d')          # time of each real-time sampling callback [s]
        self.latencies = array('d')           # t_k (realtime) or publication (lockstep) of
        #                                       sample k -> arrival of setpoint k+1 [s]
        self._pub_times: dict[int, float] = {}    # lockstep: when sample k was published
        self.k = 0                            # last sample instant published
        self.last_step = None                 # the plant's record of the last step
        self.epoch_ns = 0
        self.started = self.finished = False
        self.free_running = False             # lockstep after a watchdog trip: real-time pacing
        self.done = False                     # the node may exit
        self.intruded = False                 # a setpoint came from beside the commander
        self.fault_axes = 0                   # the axes on an end stop (bit 0 x, bit 1 y)
        self._obstacle: list | None = None    # fault injection: [axis, at, from, side]
        self._answered = False                # lockstep: the setpoint of k + 1 is in
        self._wait_since = now()
        self._last_send = 0.0
        self.resent = 0                       # lockstep: encoder samples sent again (repeats)
        self.paused = False                   # lockstep: the sample clock held (pause/step)
        self._steps = 0                       # paused: samples still to let through (step)
        self.active = False                   # managed: activated (sampling allowed)
        self.segment_starts: list[int] = []   # the sample each segment started at

    # ------------------------------------------------------------------------ state
    @property
    def lockstep(self) -> bool:
        """Stepping on the controller's setpoints (lockstep and not free running)."""
        return self.mode == 'lockstep' and not self.free_running

    @property
    def segments(self) -> int:
        """Segments started (1 once sampling started; one more per re-activation)."""
        return len(self.segment_starts)

    def t_ns(self, k: int) -> int:
        return self.epoch_ns + k * self.period_ns

    def status(self) -> int:
        if self.finished:
            return ENCODER_FINISHED
        return ENCODER_FAULT if self.amp.fault else ENCODER_OK

    def diagnostic_values(self, window: int | None) -> tuple[int, str, dict]:
        """(level, message, values) of the amplifiers' status; timing over the newest
        ``window`` samples (None or a finished run: all of them)."""
        level, message, values = hardware_status(
            self.amp, self.clock, self.plant, sample=self.k, max_samples=self.gate.end,
            mode=self.mode, dt=self.dt, started=self.started, finished=self.finished)
        values.update(timing_stats(self.tick_times, self.clock, self.latencies, self.dt,
                                   None if self.finished else window))
        values['resent'] = self.resent
        values['recorder_holds'] = self.gate.holds     # lockstep's waits for the recorder
        values['lifecycle'] = 'active' if self.active else 'inactive'
        values['segments'] = self.segments
        values['segment_starts'] = ' '.join(map(str, self.segment_starts))
        return level, message, values

    # ---------------------------------------------------------------------- sampling
    def _emit(self) -> None:
        if self.lockstep:
            self._pub_times[self.k] = self._now()
        self._publish()
        self._last_send = self._now()

    def start(self, epoch_ns: int) -> None:
        """Sampling starts: sample 0 is t = epoch_ns (lockstep: 0)."""
        self.started = True
        self.segment_starts = [0]
        self.epoch_ns = epoch_ns
        self._wait_since = self._now()
        if self.mode == 'realtime':
            self.clock.start(self._now(), 0)
        self._emit()
        if self.mode == 'realtime':
            self.amp.latch(0, self.clock.time_of(0))
        self._log('info', 'sampling started')

    def _advance(self) -> None:
        """Lockstep: latch the setpoint of instant k, integrate [t_k, t_(k+1)), publish k+1."""
        ux, uy = self.amp.latch(self.k)
        self.last_step = self.plant.step(ux, uy)
        self._end_stops()
        self.k += 1
        if self.gate.ends_at(self.k):
            self.finish(self.gate.end_reason())
            return
        self._emit()
        self._wait_since = self._now()
        if self.k == self.pause_at and not self.paused:
            self.paused, self._steps = True, 0
            self._log('info', f'paused at sample {self.k} (pause_at_sample)')
            self._held()

    def set_obstacle(self, axis: int, at_m: float, from_s: float) -> None:
        """Fault injection: from ``from_s`` of the sample clock on, the carriage cannot pass
        ``at_m`` on ``axis`` from the side it is on then; the amplifiers stay on."""
        self._obstacle = [axis, at_m, from_s, 0.0]

    def _end_stops(self) -> None:
        """An injected obstacle stops the axis (nothing trips); the hardware travel limit: an
        axis on an end stop trips the amplifiers."""
        ob = self._obstacle
        if ob is not None and (self.k + 1) * self.dt >= ob[2]:
            if not ob[3]:                      # the side it is on when the obstacle appears
                ob[3] = 1.0 if self.plant.position_m[ob[0]] >= ob[1] else -1.0
                self._log('warn', f'fault injection: an obstacle at {"xy"[ob[0]]} = '
                          f'{ob[1]:g} m from sample {self.k + 1} on')
            self.plant.block(ob[0], ob[1], ob[3])
        hits = self.plant.hit_end_stops(self.travel)
        if hits and not self.amp.fault:
            self.fault_axes = sum(1 << 'xy'.index(h[0]) for h in hits)
            self.amp.trip('travel limit: ' + '; '.join(hits))
            self._log('error', f'{self.amp.fault_reason}; zero current, fault latched')

    def finish(self, why: str) -> None:
        """Zero current, the FINISHED sample (twice: a best-effort subscriber that loses one
        still learns the end; both go before the recorder's last progress report, so every
        bag has both), the final report; exit after the linger."""
        self.finished = True
        self.amp.applied = (0, 0)
        self._emit()
        self._emit()
        self._diagnostics()
        self._log('info', f'finished after {self.k} samples ({why})')
        self.gate.finish(self._now(), self.linger_s)

    def next_instant(self) -> float | None:
        """The next real-time sample instant (None: not sampling on the wall clock)."""
        if not self.started or self.finished or self.lockstep or not self.active:
            return None
        return self.clock.next_deadline()

    def tick(self) -> None:
        """Real-time sampling: every instant t_n that has passed, oldest first.

        Integrate [t_(n-1), t_n) with the setpoint latched at t_(n-1), publish sample n, then
        latch the setpoint that applies from t_n: the newest that had arrived by t_n (a later
        one is applied from the next instant and counted late). Instants the host missed are
        integrated, published and latched the same way, late (overruns); their setpoints are
        missing, but the watchdog does not count instants whose sample went out too late to
        be answered (amplifier.latch: the emulator's own stall is not the controller's).
        """
        if self.next_instant() is None:
            return
        now = self._now()
        self.tick_times.append(now)
        for n in self.clock.due(now):
            answered_by = self.clock.time_of(n)     # sample n-1 went out before t_n?
            answerable = self._last_send < answered_by
            self.last_step = self.plant.step(*self.amp.applied)
            self._end_stops()
            self.k = n
            if self.gate.ends_at(n):
                self.finish(self.gate.end_reason())
                return
            self._emit()
            if not self.active:                    # the sample's consumer stopped sampling
                return
            self.amp.latch(n, answered_by, answerable)

    # ------------------------------------------------------------------------ inputs
    def setpoint(self, sample: int, x_da: int, y_da: int, arrival: float) -> str | None:
        """A setpoint arrived (at ``arrival``, on the clock's scale); the verdict if it was
        rejected and worth a warning, else None."""
        if not self.started or self.finished or not self.active:
            return None
        if self.lockstep:
            sent = self._pub_times.pop(sample - 1, None)
            if sent is not None:
                self.latencies.append(arrival - sent)
                if len(self._pub_times) > 1000:
                    self._pub_times = {k: v for k, v in self._pub_times.items() if k > self.k - 100}
        elif 1 <= sample <= self.k + 1:
            self.latencies.append(arrival - self.clock.time_of(sample - 1))
        verdict = self.amp.offer(sample, x_da, y_da, self.k, arrival)
        answers = self.lockstep and sample == self.k + 1
        if verdict == 'accepted' or (verdict == 'faulted' and answers):
            # a latched fault (e.g. an end stop) with the controller still answering: lockstep
            # goes on, deterministically, at zero current (the coast-down is recorded)
            if answers:
                self._answered = True
                self._try_advance()
            return None
        return verdict

    def _try_advance(self) -> None:
        """Lockstep: step once the controller answered, the recorder keeps up and the run is
        not paused (or a step lets the sample through)."""
        if (not self._answered or self.finished or not self.active
                or (self.paused and self._steps <= 0)):
            return
        if self.gate.recorder_holds(self.k, self._now()):
            return
        self._answered = False
        if self.paused:
            self._steps -= 1
        self._advance()

    def progress(self, written: int) -> None:
        """The recorder reported the last sample it wrote."""
        self.gate.progress(written)
        self._try_advance()

    def run_end(self, said: int) -> None:
        """The controller said the run's length (the contract's run end)."""
        if not self.gate.set_run_end(said):
            return
        self._log('info', f'the run ends at sample {self.gate.end} ({self.gate.end_reason()})')
        if self.started and not self.finished and self.gate.ends_at(self.k):
            self.finish(self.gate.end_reason())

    def safe_stop(self) -> None:
        """Zero current on every way out; the final sample and report if not finished."""
        self.amp.applied = (0, 0)
        if not self.finished:
            self.finished = True
            if self.started:
                self._emit()
            self._diagnostics()
