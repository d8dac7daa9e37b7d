"""The wall-clock sample clock against scripted host timelines, and the emulator's sample loop
(clock + amplifier stage + plant) on them: every instant produces its sample, in order."""
import math

import pytest

from xytable_contract.run_gate import RunGate
from xytable_hw_sim.amplifier import AmplifierStage
from xytable_hw_sim.emulator import Emulator
from xytable_hw_sim.plant import XYTablePlant
from xytable_hw_sim.rig_params import RigParams
from xytable_hw_sim.sample_clock import SampleClock
from xytable_hw_sim.table2 import table2_axes

TS = 0.005


def _clock(t0=100.0):
    c = SampleClock(TS)
    c.start(t0)
    return c


def test_on_time_ticks_give_one_instant_each():
    c = _clock()
    for k in range(1, 50):
        assert c.due(100.0 + k * TS + 1e-5) == [k]
    assert c.overruns == 0 and c.max_lateness_s == pytest.approx(1e-5)


def test_a_tick_two_and_a_half_periods_late_publishes_every_missed_instant():
    c = _clock()
    assert c.due(100.0 + TS + 1e-5) == [1]
    # the next tick comes 2.5 periods after instant 1: instants 2 and 3 have passed
    assert c.due(100.0 + 3.5 * TS) == [2, 3]
    assert c.overruns == 1                           # instant 2 was handled after instant 3 was due
    assert list(c.lateness_s)[-2:] == pytest.approx([1.5 * TS, 0.5 * TS])
    assert c.due(100.0 + 4 * TS + 1e-5) == [4]       # and the clock is back in phase


def test_a_50_ms_host_pause_loses_no_instant():
    c = _clock()
    assert c.due(100.0 + TS) == [1]
    got = c.due(100.0 + TS + 0.050)
    assert got == list(range(2, 12))                 # 10 instants, in order
    assert c.overruns == 9 and c.max_lateness_s == pytest.approx(0.050 - TS)
    assert c.next_deadline() == pytest.approx(100.0 + 12 * TS)


def test_a_burst_of_early_ticks_gives_no_instant_twice_and_none_ahead_of_time():
    c = _clock()
    assert c.due(100.0 + TS) == [1]
    for dt in (0.0, 1e-4, 2e-3, TS - 1e-6):         # timer callbacks before the next instant
        assert c.due(100.0 + TS + dt) == []
    assert c.due(100.0 + 2 * TS) == [2]              # exactly on the instant counts
    assert c.overruns == 0


def test_restart_for_the_coast_down_keeps_the_index():
    c = _clock()
    c.due(100.0 + 3 * TS)
    c.start(200.0, instant=3)
    assert c.due(200.0 + TS) == [4] and c.time_of(4) == pytest.approx(200.0 + TS)


def test_not_started_and_bad_period():
    assert SampleClock(TS).due(1e9) == []
    with pytest.raises(ValueError, match='sample period'):
        SampleClock(0.0)
    assert all(math.isnan(v) for v in SampleClock(TS).lateness_percentiles_s(50, 99))


def test_the_latch_takes_only_setpoints_that_arrived_by_the_instant():
    amp = AmplifierStage(timeout_samples=10)
    t = {k: 100.0 + k * TS for k in range(10)}
    amp.latch(0, t[0])
    amp.offer(1, 10, 10, 0, arrival_s=t[0] + 0.3 * TS)       # on time
    assert amp.latch(1, t[1]) == (10, 10)
    amp.offer(2, 20, 20, 1, arrival_s=t[2] + 0.1 * TS)       # after its instant...
    assert amp.latch(2, t[2]) == (10, 10)                    # ...even if the host latches late
    assert amp.latch(3, t[3]) == (20, 20)                    # applied at the next instant
    c = amp.counters
    assert (c.on_time, c.late, c.missing) == (1, 1, 1)


def _sample_loop(host_ticks, setpoint_of):
    """The emulator's own realtime loop (emulator.Emulator: start, then tick at each host
    wake-up) on a scripted host timeline; an ideal controller answers every sample it
    publishes 0.1 ms after the sample's instant."""
    x, y = table2_axes()
    now = [0.0]
    published = []
    gate = RunGate(max_samples=0, lag_limit=0, recorder_timeout_s=2.0, start_timeout_s=10.0,
                   created_s=0.0)
    emu = Emulator(plant=XYTablePlant(RigParams(x, y, TS), 3, (0.8, 0.8)),
                   travel=(0.3, 1.3, 0.3, 1.3), amp=AmplifierStage(timeout_samples=100),
                   mode='realtime', dt=TS, gate=gate, lockstep_timeout_s=1.0, linger_s=0.5,
                   now=lambda: now[0], wall_ns=lambda: 0,
                   publish=lambda: published.append((emu.k, emu.plant.encoder_counts())),
                   diagnostics=lambda: None, log=lambda *_: None)

    def answer(since):
        for k, _ in published[since:]:
            emu.setpoint(k + 1, *setpoint_of(k), emu.clock.time_of(k) + 1e-4)
    emu.activate()
    emu.start(0)
    answer(0)
    for t in host_ticks:
        now[0] = t
        before = len(published)
        emu.tick()
        answer(before)
    return published, emu.clock, emu.amp


def test_the_sample_loop_integrates_and_publishes_every_instant_through_host_pauses():
    smooth = [k * TS + 2e-5 for k in range(1, 41)]
    paused = [t for t in smooth if not 0.05 < t < 0.10] + [0.1003]
    paused.sort()
    a, _, amp_a = _sample_loop(smooth, lambda n: (300, -200))
    b, clock, amp = _sample_loop(paused, lambda n: (300, -200))
    assert [k for k, _ in a] == [k for k, _ in b] == list(range(41))   # every instant, in order
    assert clock.overruns >= 9
    assert amp_a.counters.on_time == 40 and amp_a.counters.missing == 0
    # the samples of the pause went out late, so their setpoints could not come in time:
    # missing, the previous one held, and not held against the controller by the watchdog
    assert amp.counters.missing >= 9 and not amp.fault
    # the plant integrated the same instants with the latched setpoints: same readings
    # whenever the setpoint does not depend on the host (a late host only delays publication)
    assert a == b
