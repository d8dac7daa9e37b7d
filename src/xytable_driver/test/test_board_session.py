"""The driver's host-side view of the board on scripted frames and times: samples, the run
end, a board reset, a silent board, a failed write, out-of-range setpoints, the report."""
from xytable_contract import wire as P
from xytable_contract.codes import ENCODER_FAULT, ENCODER_OK
from xytable_contract.run_gate import RunGate
from xytable_driver.board_session import BoardSession


def _session(max_samples=0):
    gate = RunGate(max_samples=max_samples, lag_limit=0, recorder_timeout_s=5.0,
                   start_timeout_s=10.0, created_s=0.0)
    return BoardSession(gate=gate, board_timeout_s=0.5, now=0.0)


def _frame(ftype, *fields):
    return P.Frame(ftype, 0, tuple(fields))


def test_samples_pass_through_and_the_run_ends_where_said():
    s = _session()
    assert s.on_frame(_frame(P.HELLO, 0x1234, 1, P.STATE_IDLE), 0.1) is None
    s.armed_now(0.2)
    s.gate.set_run_end(3)
    assert s.on_frame(_frame(P.SAMPLE, 1, 10, -10, 0), 0.3) == ('sample', ENCODER_OK)
    assert (s.last_k, s.last_counts) == (1, (10, -10))
    assert s.on_frame(_frame(P.SAMPLE, 2, 11, -11, 1), 0.3) == ('sample', ENCODER_FAULT)
    assert s.on_frame(_frame(P.SAMPLE, 3, 12, -12, 0), 0.3) == ('finish',)
    s.finish(0.4)
    assert s.on_frame(_frame(P.SAMPLE, 4, 13, -13, 0), 0.4) is None and s.last_k == 3
    assert s.status(P.FrameParser(), 'lockstep', 'pty')[1] == 'finished'
    assert s.gate.exit_check(1.0, 3) == 'exit'


def test_a_board_reset_while_armed_is_a_fault_until_rearmed():
    s = _session()
    s.on_frame(_frame(P.HELLO, 1, 1, P.STATE_IDLE), 0.0)
    s.armed_now(0.1)
    action = s.on_frame(_frame(P.HELLO, 2, 1, P.STATE_IDLE), 0.2)
    assert action[0] == 'reset' and '0x1 -> 0x2' in action[1]
    assert not s.armed and s.counts['board_resets'] == 1
    assert not s.accepts_setpoint(0, 0)
    level, message, values = s.status(P.FrameParser(), 'realtime', 'pty')
    assert level == 2 and 'board reset' in message and values['fault']
    s.armed_now(0.3)
    assert s.accepts_setpoint(0, 0) and not s.fault


def test_after_a_board_reset_the_hosts_sample_numbers_go_on():
    """The rebooted board counts from 0 again; the host's samples continue from the one after
    the last it published, its setpoints go to the board under the board's numbers, and a
    fault the board reports names the host's sample."""
    s = _session()
    s.on_frame(_frame(P.HELLO, 1, 1, P.STATE_IDLE), 0.0)
    s.armed_now(0.1)
    for k in range(301):
        s.on_frame(_frame(P.SAMPLE, k, k, -k, 0), 0.2)
    assert s.last_k == 300 and s.board_sample(301) == 301
    assert s.on_frame(_frame(P.HELLO, 2, 1, P.STATE_IDLE), 0.3)[0] == 'reset'
    s.armed_now(0.4)                                  # deactivate -> activate re-arms it
    assert s.on_frame(_frame(P.SAMPLE, 0, 7, -7, 0), 0.5) == ('sample', ENCODER_OK)
    assert (s.last_k, s.last_counts) == (301, (7, -7))
    s.on_frame(_frame(P.SAMPLE, 1, 8, -8, 0), 0.5)
    assert s.last_k == 302 and s.board_sample(303) == 2
    s.on_frame(_frame(P.FAULT, 5, 1, 1, 9, -9), 0.6)
    assert 'at sample 306' in s.board_fault
    s.on_frame(_frame(P.HELLO, 2, 1, P.STATE_IDLE), 0.7)   # the same boot says hello again
    assert s.offset == 301


def test_host_safety_checks():
    s = _session()
    s.on_frame(_frame(P.HELLO, 1, 1, P.STATE_IDLE), 0.0)
    s.armed_now(0.0)
    assert not s.accepts_setpoint(40000, 0) and s.counts['rejected_range'] == 1
    assert s.board_silent(0.4) is None
    assert 'board silent for 0.60 s' in s.board_silent(0.6)
    assert s.board_silent(0.7) is None and s.counts['board_timeouts'] == 1   # once
    t = _session()
    t.armed_now(0.0)
    assert 'could not be written' in t.link_failed(OSError('write timeout'))
    assert t.link_failed(OSError('again')) is None and t.counts['link_write_errors'] == 2


def test_the_board_fault_and_counters_reach_the_report():
    s = _session()
    s.armed_now(0.0)
    s.on_frame(_frame(P.COUNTERS, 0, 0, 2, 1, 0, 5, 1), 0.1)
    action = s.on_frame(_frame(P.FAULT, 77, P.FAULT_TRAVEL_LIMIT, 0b10, 5, 99), 0.1)
    assert action == ('log-error', 'board tripped: travel limit (end stop) at sample 77: '
                                   'y = 99 counts')
    assert s.on_frame(_frame(P.FAULT, 78, P.FAULT_TRAVEL_LIMIT, 0b10, 5, 99), 0.2) is None
    level, message, values = s.status(P.FrameParser(), 'realtime', 'pty')
    assert level == 2 and 'travel limit' in message
    assert (values['late'], values['missing'], values['saturated'], values['board_faults']) \
        == (2, 1, 5, 1)
