"""The emulator's run control from outside the sample path: a mixin of
:class:`emulator.Emulator` (the same pure state machine; no rclpy).

Pause and step (lockstep only): paused, the emulator holds the answered setpoint instead of
stepping, so the sample clock stops and every node waits on it; nothing repeats and the
watchdog does not count the pause. ``step(n)`` lets n more samples through, then it holds
again; ``resume()`` goes on. The plant sees the same setpoints in the same order, so the run
is the run never paused.

Managed (the node is a lifecycle node, :mod:`sim_node`): sampling starts only once the
emulator is activated (:meth:`activate`) and the graph is ready. :meth:`deactivate` outputs zero current
and stops the sample clock (lockstep and realtime: no instant passes for the plant while
inactive, so it resumes from the state it had). A latched fault (watchdog, end stop, an
intruder) holds zero current until deactivate -> activate, which clears it and starts a new
segment of the run at the next sample: the sample numbers go on, a realtime run's stamps jump
to the wall clock of the re-activation.

The poll (every few tens of ms) starts the run once the graph is ready, repeats sample 0 until
the controller answers (the handshake), resends a sample whose setpoint is overdue, and trips
the lockstep watchdog when the controller stays silent.
"""
from __future__ import annotations

HANDSHAKE_REPEAT_S = 0.2     # lockstep: sample 0 is repeated this often until answered [s]
# lockstep: a later sample is sent again when its setpoint has not come this long: a message
# lost on the way (either way) is otherwise repaired only at the writer's next heartbeat
# (3 s under Fast DDS's default profile, which a user's own profile may keep), while the
# whole run waits [s]
RESEND_S = 0.5


class EmulatorControl:
    """Pause and step, activate and deactivate, an intruder, the poll."""

    # ---------------------------------------------------------------------- pause/step
    def _pausable(self) -> str:
        """Why the sample clock cannot be held now ('' if it can)."""
        if self.mode != 'lockstep':
            return ('pause works in lockstep only: a realtime run follows the wall clock, '
                    'as the rig does')
        if self.free_running:
            return 'the watchdog tripped: the emulator runs free on the wall clock'
        if self.finished:
            return 'the run is finished'
        return ''

    def pause(self) -> tuple[bool, str]:
        """Hold the sample clock after the current sample: (done, what happened)."""
        why = self._pausable()
        if why:
            return False, why
        self.paused, self._steps = True, 0
        self._log('info', f'paused at sample {self.k}')
        return True, f'paused at sample {self.k}'

    def resume(self) -> tuple[bool, str]:
        """Let the sample clock go on (the wait while paused counts for nothing)."""
        if not self.paused:
            return False, 'not paused'
        self.paused, self._steps = False, 0
        said = f'resumed at sample {self.k}'
        self._log('info', said)
        self._restart_waits()          # an answer held by the pause goes through now
        return True, said

    def step(self, samples: int) -> tuple[bool, str, int]:
        """Paused: let ``samples`` more samples through, then hold again: (done, what
        happened, the sample it will hold at)."""
        why = self._pausable() or ('' if self.paused else 'not paused (~/pause first)')
        if why or samples < 1:
            return False, why or f'samples = {samples}: must be at least 1', self.k
        self._steps += int(samples)
        target = self.k + self._steps
        self._restart_waits()
        return True, f'stepping to sample {target}', target

    def _restart_waits(self) -> None:
        """The repeat and watchdog timers start again now: a pause is nobody's silence."""
        now = self._now()
        self._wait_since = self._last_send = now
        self._try_advance()

    # ------------------------------------------------------------------- lifecycle
    def intrusion(self, reason: str) -> None:
        """Someone beside the commander sends setpoints (xytable_contract.commander): zero
        current and a latched fault, reported at once; the run is a failure."""
        if self.finished:
            return
        self.intruded = True
        self.amp.trip(reason)
        self._log('error', f'{reason}; zero current, fault latched')
        self._diagnostics()

    def activate(self) -> tuple[bool, str]:
        """Enable the amplifiers: (done, what happened). Before the start: sampling starts
        once the graph is ready (the start timeout counts from now). After a deactivate: the
        latched fault, if any, is cleared and a new segment starts at the next sample."""
        if self.finished:
            return False, f'the run is finished (at sample {self.k})'
        if self.active:
            return True, 'active already'
        now = self._now()
        self.active = True
        if not self.started:
            self.gate.created_s = now
            return True, 'amplifiers enabled: sampling starts when the graph is ready'
        cleared = self.amp.fault_reason if self.amp.fault else ''
        self.amp.rearm(self.k)
        self.fault_axes = 0
        self.free_running = False
        self.segment_starts.append(self.k + 1)
        self._wait_since = self._last_send = now
        if self.mode == 'realtime':
            # the sample clock goes on from sample k, now; the stamps follow the wall clock
            self.clock.start(now, self.k)
            self.epoch_ns = self._wall_ns() - self.k * self.period_ns
            self.amp.latch(self.k, self.clock.time_of(self.k))
        said = (f'activated at sample {self.k}: segment {self.segments} starts at sample '
                f'{self.k + 1}' + (f'; fault cleared ({cleared})' if cleared else ''))
        self._log('info', said)
        if self.lockstep:
            if self._answered:
                self._try_advance()
            else:
                self._emit()              # sample k again, status OK: the controller answers
        return True, said

    def deactivate(self) -> tuple[bool, str]:
        """Zero current and the sample clock stopped: (done, what happened). Whatever was
        published stays published (the bag keeps everything)."""
        if not self.active:
            return True, 'inactive already'
        self.active = False
        self.amp.applied = (0, 0)
        if not self.started or self.finished:
            return True, 'inactive' + (' (the run is finished)' if self.finished else '')
        said = (f'deactivated at sample {self.k}: zero current, sample clock stopped'
                + (f' (fault latched: {self.amp.fault_reason})' if self.amp.fault else ''))
        self._log('info', said)
        self._diagnostics()
        return True, said

    # ------------------------------------------------------------------- housekeeping
    def poll(self, graph_ready: bool) -> str | None:
        """Every few tens of ms: start, the lockstep watchdog and handshake, the exit. Before
        the start, the gate's verdict ('wait', 'start', 'timeout'); else None."""
        now = self._now()
        if self.gate.finished:
            verdict = self.gate.exit_check(now, self.k)
            if verdict != 'stay':
                if verdict == 'exit-lagging':
                    self._log('error', f'recorder reported sample {self.gate.recorded} of '
                              f'{self.k} at the end; stopping anyway (its bag may lack the tail)')
                self.done = True
            return None
        if not self.started:
            if not self.active:           # configured, not activated: nothing can time out
                self.gate.created_s = now
                return 'wait'
            verdict = self.gate.start_check(now, graph_ready)
            if verdict == 'start':
                self.start(0 if self.mode == 'lockstep' else self._wall_ns())
            return verdict
        if self.lockstep and not self.finished and self.active:
            self._poll_lockstep(now)
        return None

    def _poll_lockstep(self, now: float) -> None:
        """Lockstep: the sample-0 handshake, a silent recorder, the controller's watchdog."""
        if self.paused and self._steps <= 0 and (self._answered or self.k > 0):
            # held: nothing is overdue (sample 0 is still repeated until answered, so that a
            # run started paused has its handshake)
            self._wait_since = self._last_send = now
            return
        silent = now - self._last_send
        if silent > (self.handshake_s if self.k == 0 else self.resend_s):
            # handshake: sample 0 again until the controller answers; later, a sample whose
            # setpoint is overdue (a message lost in transport): only the encoder sample
            self._resend()
            self.resent += 1
            self._last_send = now
        if self.gate.holding:
            if self.gate.recorder_given_up(now):
                self._log('error', f'recorder silent for {self.gate.recorder_timeout_s} s at '
                          f'sample {self.k} (recorder_lag_limit); continuing without waiting '
                          'for it')
                self._try_advance()
            return                     # the controller has answered: not a watchdog case
        if now - self._wait_since > self.lockstep_timeout_s:
            self.amp.trip(f'controller silent for {now - self._wait_since:.2f} s at sample '
                          f'{self.k} (lockstep_timeout_s = {self.lockstep_timeout_s})')
            self._log('error', f'watchdog: {self.amp.fault_reason}; zero current, fault latched')
            self._diagnostics()
            self.clock.start(self._now(), self.k)
            self.free_running = True
