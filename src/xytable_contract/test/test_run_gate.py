"""The hardware side's run protocol (start, recorder pacing, run end, exit) on scripted times."""
from xytable_contract.run_gate import RECORDER_END_WAIT_S, RunGate, SETTLE_S


def _gate(**kw):
    args = dict(max_samples=0, lag_limit=0, recorder_timeout_s=5.0, start_timeout_s=10.0,
                created_s=0.0)
    args.update(kw)
    return RunGate(**args)


def test_start_after_the_graph_stays_ready_for_the_settle_time():
    g = _gate()
    assert g.start_check(1.0, True) == 'wait' and g.settling
    assert g.start_check(1.0 + SETTLE_S / 2, False) == 'wait' and not g.settling   # dropped
    assert g.start_check(2.0, True) == 'wait'
    assert g.start_check(2.0 + SETTLE_S + 0.01, True) == 'start'


def test_a_pacing_recorder_must_be_ready_and_no_start_is_a_timeout():
    g = _gate(lag_limit=50)
    assert not g.recorder_ready
    assert g.start_check(1.0, True) == 'wait' and not g.settling
    assert g.start_check(10.5, True) == 'timeout'
    g.progress(0)
    assert g.recorder_ready


def test_the_run_ends_at_the_sooner_of_the_cap_and_the_said_length():
    g = _gate(max_samples=1000)
    assert g.end == 1000 and g.ends_at(1000) and not g.ends_at(999)
    assert g.end_reason() == 'reached max_samples'
    assert g.set_run_end(800) and g.end == 800 and g.end_reason() == 'end of the run'
    assert not g.set_run_end(800)                     # unchanged
    assert g.set_run_end(1200) and g.end == 1000      # a longer run: the cap still bounds it
    free = _gate()
    assert not free.ends_at(10 ** 9)                  # no end said, no cap: runs on


def test_recorder_pacing_holds_and_a_silent_recorder_is_given_up_on():
    g = _gate(lag_limit=10, recorder_timeout_s=2.0)
    g.progress(5)
    assert not g.recorder_holds(15, 0.0) and not g.holding
    assert g.recorder_holds(16, 1.0) and g.holding and g.holds == 1
    assert not g.recorder_given_up(2.9)               # 1.9 s silent
    assert g.recorder_holds(16, 3.0) and g.holds == 1  # still held, since 1.0: one wait
    assert g.recorder_given_up(3.1) and g.lag_limit == 0 and not g.holding
    assert not g.recorder_holds(10 ** 6, 4.0)         # pacing is off
    h = _gate(lag_limit=10)
    h.progress(5)
    for k, held in ((16, True), (16, True), (15, False), (17, True)):
        assert h.recorder_holds(k, 0.0) == held
    h.progress(20)
    assert not h.recorder_holds(17, 0.0) and h.holds == 2   # each wait counted once


def test_exit_after_the_linger_and_once_the_recorder_has_the_last_sample():
    g = _gate(lag_limit=10)
    g.progress(90)
    g.finish(100.0, 0.5)
    assert g.finished
    assert g.exit_check(100.2, 100) == 'stay'         # linger
    assert g.exit_check(101.0, 100) == 'stay'         # the recorder has 90 of 100
    g.progress(100)
    assert g.exit_check(101.0, 100) == 'exit'
    h = _gate(lag_limit=10, recorder_timeout_s=30.0)
    h.progress(90)
    h.finish(0.0, 0.5)
    assert h.exit_check(RECORDER_END_WAIT_S - 0.1, 100) == 'stay'
    assert h.exit_check(RECORDER_END_WAIT_S + 0.1, 100) == 'exit-lagging'
    quiet = _gate()                                   # no recorder reports: the linger only
    quiet.finish(0.0, 0.5)
    assert quiet.exit_check(0.6, 100) == 'exit'
