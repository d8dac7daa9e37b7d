"""The emulator's sample loop (pure core) on a scripted clock: the lockstep handshake and
stepping, recorder pacing, the watchdog, the run end, real-time sampling through a host pause,
the safe stop, and the managed states (activate, deactivate, a fault reset)."""
import pytest

from xytable_contract.run_gate import SETTLE_S, RunGate
from xytable_hw_sim.amplifier import AmplifierStage
from xytable_contract.codes import (ENCODER_FAULT as STATUS_FAULT,
                                   ENCODER_FINISHED as STATUS_FINISHED, ENCODER_OK as STATUS_OK)
from xytable_hw_sim.emulator import Emulator
from xytable_hw_sim.plant import XYTablePlant
from xytable_hw_sim.rig_params import RigParams
from xytable_hw_sim.table2 import table2_axes

TS = 0.005
TRAVEL = (0.3, 1.3, 0.3, 1.3)


class Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def _emulator(mode='lockstep', max_samples=0, lag_limit=0, lockstep_timeout_s=1.0, active=True,
              **extra):
    x, y = table2_axes()
    clock, out, logs, diags = Clock(), [], [], []
    gate = RunGate(max_samples=max_samples, lag_limit=lag_limit, recorder_timeout_s=2.0,
                   start_timeout_s=10.0, created_s=clock.t)
    emu = Emulator(plant=XYTablePlant(RigParams(x, y, TS), 1, (0.8, 0.8)), travel=TRAVEL,
                   amp=AmplifierStage(timeout_samples=4), mode=mode, dt=TS, gate=gate,
                   lockstep_timeout_s=lockstep_timeout_s, linger_s=0.5, now=clock,
                   wall_ns=lambda: 1_000_000_000,
                   publish=lambda: out.append((emu.k, emu.status(), emu.t_ns(emu.k))),
                   diagnostics=lambda: diags.append(emu.diagnostic_values(None)),
                   log=lambda level, text: logs.append((level, text)), **extra)
    if active:
        emu.activate()
    return emu, clock, out, logs, diags


def _started(emu, clock):
    assert emu.poll(True) == 'wait'
    clock.t += SETTLE_S + 0.01
    assert emu.poll(True) == 'start'
    assert emu.started


def test_lockstep_handshake_then_one_step_per_answered_setpoint():
    emu, clock, out, _logs, _ = _emulator()
    _started(emu, clock)
    assert out == [(0, STATUS_OK, 0)]
    clock.t += 0.25
    emu.poll(True)
    assert [k for k, *_ in out] == [0, 0]             # sample 0 repeated until answered
    for k in range(1, 6):
        assert emu.setpoint(k, 100, -100, clock.t) is None
    assert [k for k, *_ in out][-5:] == [1, 2, 3, 4, 5]
    assert out[-1][2] == 5 * emu.period_ns            # lockstep stamps t_k = k Ts
    assert emu.setpoint(3, 0, 0, clock.t) == 'stale'  # an old sample's setpoint: rejected
    assert emu.k == 5 and len(emu.latencies) == 5


def test_an_overdue_setpoint_repeats_the_sample_and_counts_it():
    """Lockstep: sample 0 is repeated every 0.2 s until answered, a later sample after 0.5 s
    without its setpoint; each repeat is counted (diagnostics ``resent``), so a bag's message
    count can be checked against what was sent."""
    from xytable_hw_sim.emulator_control import HANDSHAKE_REPEAT_S, RESEND_S
    emu, clock, out, _logs, _ = _emulator(lockstep_timeout_s=5.0)
    _started(emu, clock)
    clock.t += HANDSHAKE_REPEAT_S + 0.01
    emu.poll(True)
    assert [k for k, *_ in out] == [0, 0] and emu.resent == 1
    for k in (1, 2):
        emu.setpoint(k, 0, 0, clock.t)
    clock.t += RESEND_S - 0.05                        # not yet overdue
    emu.poll(True)
    assert emu.resent == 1 and [k for k, *_ in out] == [0, 0, 1, 2]
    clock.t += 0.1                                    # overdue: sample 2 again
    emu.poll(True)
    assert emu.resent == 2 and [k for k, *_ in out] == [0, 0, 1, 2, 2]
    emu.setpoint(3, 0, 0, clock.t)
    assert emu.k == 3 and emu.diagnostic_values(None)[2]['resent'] == 2
    assert not emu.amp.fault


def test_a_recorder_behind_holds_the_run_and_its_progress_releases_it():
    emu, clock, out, logs, _ = _emulator(lag_limit=2)
    emu.progress(0)
    _started(emu, clock)
    for k in (1, 2, 3):
        emu.setpoint(k, 0, 0, clock.t)
    assert emu.k == 3
    emu.setpoint(4, 0, 0, clock.t)                    # 3 ahead of the recorder: held
    assert emu.k == 3 and emu.gate.holding
    emu.progress(2)
    assert emu.k == 4 and not emu.gate.holding
    emu.setpoint(5, 0, 0, clock.t)
    emu.setpoint(6, 0, 0, clock.t)
    assert emu.k == 5 and emu.gate.holding            # recorder at 2
    clock.t += 2.5                                    # recorder silent for 2.5 s > 2 s
    emu.poll(True)
    assert emu.k == 6 and emu.gate.lag_limit == 0
    assert any('recorder silent' in text for _, text in logs)
    assert not emu.amp.fault                          # a silent recorder is not a watchdog case


def _silent_after_sample_1(emu, clock, x_da=2000):
    """Lockstep with a 0.5 s watchdog: sample 1 answered, then the controller is silent."""
    _started(emu, clock)
    emu.setpoint(1, x_da, x_da, clock.t)
    clock.t += 0.6
    emu.poll(True)


def test_a_silent_controller_trips_the_watchdog_and_the_emulator_runs_free():
    emu, clock, out, logs, diags = _emulator(lockstep_timeout_s=0.5)
    _silent_after_sample_1(emu, clock)
    assert emu.amp.fault and emu.free_running and emu.amp.applied == (0, 0)
    assert diags and diags[-1][0] == 2               # an ERROR report at once
    assert emu.next_instant() == pytest.approx(clock.t + TS)
    clock.t += 3 * TS + 1e-4
    emu.tick()
    assert [k for k, *_ in out][-3:] == [2, 3, 4]     # the coast-down, every instant
    assert out[-1][1] == STATUS_FAULT
    assert 'watchdog' in logs[-1][1]


def test_the_run_ends_where_the_controller_said():
    emu, clock, out, logs, diags = _emulator(max_samples=100)
    _started(emu, clock)
    emu.run_end(3)
    assert emu.gate.end == 3
    for k in (1, 2, 3):
        emu.setpoint(k, 500, 500, clock.t)
    assert emu.finished and out[-1][:2] == (3, STATUS_FINISHED)
    assert emu.amp.applied == (0, 0) and diags[-1][1] == 'finished'
    assert emu.setpoint(4, 500, 500, clock.t) is None and emu.k == 3
    clock.t += 0.6
    emu.poll(True)
    assert emu.done and out[-1][:2] == (3, STATUS_FINISHED)   # the second FINISHED sample


def test_realtime_publishes_every_instant_through_a_host_pause_in_order():
    emu, clock, out, _logs, _ = _emulator(mode='realtime', max_samples=40)
    _started(emu, clock)
    assert out[0] == (0, STATUS_OK, 1_000_000_000)    # stamped on the wall clock
    t0 = clock.t
    for k in range(1, 5):
        clock.t = t0 + k * TS + 1e-4
        emu.setpoint(k + 1, 300, 300, clock.t)
        emu.tick()
    clock.t = t0 + 14 * TS + 1e-4                     # a 50 ms pause of the host
    emu.tick()
    ks = [k for k, *_ in out]
    assert ks == list(range(15)) and emu.clock.overruns == 9
    clock.t = t0 + 40 * TS + 1e-4
    emu.tick()
    assert emu.finished and [k for k, *_ in out][-1] == 40 and out[-1][1] == STATUS_FINISHED


def test_safe_stop_zeroes_the_current_and_reports():
    emu, clock, out, _logs, diags = _emulator()
    _started(emu, clock)
    emu.setpoint(1, 3000, -3000, clock.t)
    emu.safe_stop()
    assert emu.amp.applied == (0, 0) and emu.finished
    assert out[-1][1] == STATUS_FINISHED and diags


def test_the_emulators_own_stall_does_not_trip_the_watchdog_but_a_dead_controller_does():
    """A 100 ms pause of the emulating host at 200 Hz (20 instants, the watchdog 4): the
    instants caught up after it had their samples out too late to be answered, so their
    setpoints count as missing but not against the controller; a controller that stays
    silent afterwards still trips the watchdog."""
    emu, clock, out, _logs, _ = _emulator(mode='realtime')
    _started(emu, clock)
    t0 = clock.t
    for k in range(1, 4):                              # on time, answered
        clock.t = t0 + k * TS + 1e-4
        emu.setpoint(k + 1, 100, 100, clock.t)
        emu.tick()
    clock.t = t0 + 23 * TS + 1e-4                     # the host pauses 100 ms
    emu.setpoint(4 + 1, 100, 100, clock.t - 1e-5)     # the answer to sample 3 (late)
    emu.tick()
    assert emu.k == 23 and not emu.amp.fault and emu.clock.overruns == 19
    assert emu.amp.counters.missing >= 18
    for k in range(24, 27):                           # answered again: runs on
        clock.t = t0 + k * TS + 1e-4
        emu.setpoint(k, 100, 100, clock.t - 2e-4)
        emu.tick()
    assert not emu.amp.fault
    for k in range(27, 40):                           # the controller dies
        clock.t = t0 + k * TS + 1e-4
        emu.tick()
    assert emu.amp.fault and 'no valid setpoint' in emu.amp.fault_reason


def _answer(emu, clock, until, x_da=100):
    """The controller's part: answer every sample the emulator sends, up to ``until``."""
    while emu.k < until and not emu.finished:
        k = emu.k
        emu.setpoint(k + 1, x_da + k, -x_da, clock.t)
        if emu.k == k:               # held (paused): the answer waits in the emulator
            return


def test_pause_holds_the_clock_step_lets_n_through_and_nothing_times_out():
    """Lockstep pause/step/resume (~/pause, ~/step, ~/resume): paused, the answered setpoint
    is held, no sample is repeated and the watchdog does not trip however long the pause;
    step(n) lets exactly n samples through; the plant's trajectory equals an unpaused run's."""
    emu, clock, out, logs, _ = _emulator(lockstep_timeout_s=1.0)
    ref, rclock, rout, _rl, _ = _emulator(lockstep_timeout_s=1.0)
    _started(emu, clock)
    _started(ref, rclock)
    _answer(emu, clock, 10)
    assert emu.pause() == (True, 'paused at sample 10')
    emu.setpoint(11, 110, -100, clock.t)              # answered, and held
    assert emu.k == 10
    for _ in range(50):                               # 5 s: beyond the 1 s watchdog
        clock.t += 0.1
        emu.poll(True)
    assert emu.k == 10 and not emu.amp.fault and emu.resent == 0
    assert emu.step(0)[0] is False
    assert emu.step(3) == (True, 'stepping to sample 13', 13)
    assert emu.k == 11                                # the held answer went through
    _answer(emu, clock, 20)
    assert emu.k == 13 and emu.paused                 # then it holds again
    clock.t += 3.0
    emu.poll(True)
    assert not emu.amp.fault and emu.resent == 0
    assert emu.resume() == (True, 'resumed at sample 13')
    assert emu.resume()[0] is False
    assert emu.k == 14                                # the held answer went through
    _answer(emu, clock, 30)
    _answer(ref, rclock, 30)
    assert emu.k == ref.k == 30
    assert emu.plant.position_m == ref.plant.position_m   # bit for bit: the run never paused
    assert ('info', 'paused at sample 10') in logs


def test_pause_at_sample_holds_once_that_sample_is_out_and_the_run_is_the_run_never_paused():
    """pause_at_sample N: the clock holds once sample N is published (the node is told, to
    say table/paused), whatever the host's speed; resume goes on and the plant's path equals
    an unpaused run's."""
    held = []
    emu, clock, out, logs, _ = _emulator(lockstep_timeout_s=1.0, pause_at=12,
                                         held=lambda: held.append(emu.k))
    ref, rclock, _rout, _rl, _ = _emulator(lockstep_timeout_s=1.0)
    _started(emu, clock)
    _started(ref, rclock)
    _answer(emu, clock, 30)
    assert emu.k == 12 and emu.paused and held == [12]
    assert out[-1][0] == 12                           # sample 12 is out, 13 is not
    for _ in range(30):                               # 3 s: beyond the 1 s watchdog
        clock.t += 0.1
        emu.poll(True)
    assert emu.k == 12 and not emu.amp.fault and emu.resent == 0
    assert emu.resume() == (True, 'resumed at sample 12')
    _answer(emu, clock, 30)
    _answer(ref, rclock, 30)
    assert emu.k == ref.k == 30 and held == [12]      # once: not again after the resume
    assert emu.plant.position_m == ref.plant.position_m
    assert ('info', 'paused at sample 12 (pause_at_sample)') in logs


def test_pause_is_refused_in_realtime_and_after_a_watchdog_trip():
    emu, clock, *_ = _emulator(mode='realtime')
    done, why = emu.pause()
    assert not done and 'lockstep only' in why
    emu, clock, *_ = _emulator(lockstep_timeout_s=0.5)
    _started(emu, clock)
    emu.setpoint(1, 0, 0, clock.t)
    clock.t += 1.0
    emu.poll(True)                                    # the controller went silent
    assert emu.amp.fault and emu.free_running
    assert emu.pause()[0] is False and emu.step(1)[0] is False


def test_an_inactive_emulator_never_starts_nor_times_out_and_starts_once_activated():
    emu, clock, out, _logs, _ = _emulator(active=False)
    for _ in range(30):                               # 30 s: beyond the 10 s start timeout
        clock.t += 1.0
        assert emu.poll(True) == 'wait'
    assert not emu.started and out == []
    assert emu.activate() == (True, 'amplifiers enabled: sampling starts when the graph is ready')
    _started(emu, clock)
    assert emu.segments == 1 and emu.segment_starts == [0]


def test_realtime_fault_deactivate_activate_starts_a_second_segment():
    """A latched fault holds zero current while active; deactivate stops the sample clock
    (no instant passes, setpoints are not taken); activate clears the fault and a new segment
    starts at the next sample, stamped on the wall clock of the re-activation."""
    emu, clock, out, logs, diags = _emulator(mode='realtime')
    _started(emu, clock)
    t0 = clock.t
    for k in range(1, 4):
        clock.t = t0 + k * TS + 1e-4
        emu.setpoint(k + 1, 500, 500, clock.t)
        emu.tick()
    emu.intrusion('intruder on table/setpoint: /rogue')
    clock.t = t0 + 5 * TS + 1e-4
    emu.setpoint(6, 500, 500, clock.t)
    emu.tick()
    assert emu.amp.fault and emu.amp.applied == (0, 0) and out[-1][:2] == (5, STATUS_FAULT)
    done, said = emu.deactivate()
    assert done and 'zero current, sample clock stopped' in said and 'intruder' in said
    assert emu.next_instant() is None
    clock.t += 2.0                                    # nothing passes while inactive
    emu.tick()
    emu.poll(True)
    assert emu.setpoint(6, 900, 900, clock.t) is None and emu.k == 5 and len(out) == 6
    assert emu.amp.applied == (0, 0)
    done, said = emu.activate()
    assert done and 'segment 2 starts at sample 6' in said and 'fault cleared (intruder' in said
    assert not emu.amp.fault and emu.segment_starts == [0, 6]
    t1 = clock.t
    assert emu.next_instant() == pytest.approx(t1 + TS)
    for k in range(6, 9):
        clock.t = t1 + (k - 5) * TS + 1e-4
        emu.setpoint(k + 1, 300, 300, clock.t)
        emu.tick()
    assert [k for k, *_ in out][-3:] == [6, 7, 8] and out[-1][1] == STATUS_OK
    assert emu.amp.applied == (300, 300)              # commanded again
    # the stamps: sample 6 is the wall clock at the re-activation plus one period
    assert out[-3][2] == 1_000_000_000 + emu.period_ns


def test_lockstep_watchdog_trip_then_deactivate_activate_goes_back_to_lockstep():
    emu, clock, out, logs, _ = _emulator(lockstep_timeout_s=0.5)
    _silent_after_sample_1(emu, clock, 100)
    assert emu.amp.fault and emu.free_running
    clock.t += 2 * TS + 1e-4
    emu.tick()
    k = emu.k
    assert emu.deactivate()[0]
    clock.t += 5.0
    emu.tick()
    emu.poll(True)
    assert emu.k == k                                 # stopped, and no watchdog case
    assert emu.activate()[0]
    assert not emu.free_running and emu.lockstep and not emu.amp.fault
    assert out[-1] == (k, STATUS_OK, k * emu.period_ns)   # sample k again: answer it
    emu.setpoint(k + 1, 200, 200, clock.t)
    assert emu.k == k + 1 and out[-1][1] == STATUS_OK


def test_activate_is_refused_once_the_run_is_finished():
    emu, clock, out, *_ = _emulator(max_samples=100)
    _started(emu, clock)
    emu.run_end(1)
    emu.setpoint(1, 0, 0, clock.t)
    assert emu.finished
    assert emu.deactivate()[0]
    done, why = emu.activate()
    assert not done and 'finished' in why
