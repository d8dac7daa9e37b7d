"""The amplifier stage's latching, validation and watchdog (hardware contract)."""
from xytable_hw_sim.amplifier import AmplifierStage


def test_on_time_setpoints_apply_from_their_instant():
    a = AmplifierStage(timeout_samples=10)
    assert a.latch(0) == (0, 0)
    assert a.offer(1, 5, 6, now_instant=0) == 'accepted'
    assert a.latch(1) == (5, 6)
    assert a.counters.on_time == 1 and a.counters.late == 0


def test_late_setpoint_applies_at_next_instant_and_is_counted():
    a = AmplifierStage(timeout_samples=10)
    a.latch(0)
    a.offer(1, 5, 5, 0)
    a.latch(1)
    assert a.latch(2) == (5, 5)          # setpoint for 2 missing: hold
    assert a.counters.missing == 1
    assert a.offer(2, 7, 7, now_instant=2) == 'accepted'   # arrives after t_2
    assert a.latch(3) == (7, 7)
    assert a.counters.late == 1


def test_stale_duplicate_wrong_and_range_rejected():
    a = AmplifierStage(timeout_samples=10, max_lead=2)
    a.latch(0)
    a.offer(1, 1, 1, 0)
    assert a.offer(1, 2, 2, 0) == 'stale'            # duplicate
    a.latch(1)
    assert a.offer(1, 3, 3, 1) == 'stale'            # out of order / already applied
    assert a.offer(9, 3, 3, 1) == 'wrong_sample'
    assert a.offer(2, 40000, 0, 1) == 'range'
    assert a.counters.rejected == 4
    assert a.latch(2) == (1, 1)                      # nothing rejected was applied


def test_watchdog_trips_to_zero_and_latches_until_rearmed():
    a = AmplifierStage(timeout_samples=3)
    a.latch(0)
    a.offer(1, 100, 100, 0)
    assert a.latch(1) == (100, 100)
    for k in range(2, 4):               # the last setpoint came during [t_0, t_1)
        a.latch(k)
    assert not a.fault
    assert a.latch(4) == (0, 0) and a.fault   # 4 periods > 3 without a valid setpoint
    assert a.offer(6, 50, 50, 5) == 'faulted'
    assert a.latch(6) == (0, 0)
    a.rearm(6)
    assert a.offer(7, 50, 50, 6) == 'accepted' and a.latch(7) == (50, 50)
    assert a.counters.faults == 1


def test_the_longest_silence_the_watchdog_counted_is_kept_with_its_instant():
    """On time every period is a silence of 1; a 3-period gap below the timeout is kept with
    the instant it ended at, and the trip's own count too."""
    a = AmplifierStage(timeout_samples=4)
    a.latch(0)
    for k in range(1, 5):
        a.offer(k, 10, 10, k - 1)
        a.latch(k)
    assert (a.silence_max, a.silence_max_at) == (1, 1)
    for k in range(5, 8):               # setpoints for 5..7 never come; 8 comes during [t_7, t_8)
        a.latch(k)
    a.offer(8, 10, 10, 7)
    a.latch(8)
    assert (a.silence_max, a.silence_max_at) == (4, 7) and not a.fault
    for k in range(9, 14):
        a.latch(k)
    assert a.fault and (a.silence_max, a.silence_max_at) == (5, 12)
    a.latch(14)                         # faulted: no longer counted
    assert a.silence_max == 5
