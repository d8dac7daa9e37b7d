"""The emulated board's firmware (no ROS, no wire: a scripted clock and a fake link) around
the emulator's core: ARM, lockstep stepping and resends, STOP and re-ARM, a reboot, the end
stop's FAULT frame with its axis, the lockstep watchdog, realtime sampling; and a lockstep run
behind the wire is the emulator core's run, bit for bit."""
import pytest

from xytable_contract import wire as P
from xytable_contract.run_gate import RunGate
from xytable_hw_sim.amplifier import AmplifierStage
from xytable_hw_sim.board import COUNTERS_EVERY, WIRE_RESEND_S, Board, arg_parser
from xytable_hw_sim.emulator import Emulator
from xytable_hw_sim.plant import XYTablePlant
from xytable_hw_sim.rig_params import RigParams
from xytable_hw_sim.table2 import table2_axes

RATE = 200.0
PERIOD_US = int(1e6 / RATE)


class Clock:
    def __init__(self):
        self.t = 50.0

    def __call__(self):
        return self.t


class Wire:
    """The board's frames, decoded."""

    def __init__(self):
        self.parser = P.FrameParser()
        self.frames: list[P.Frame] = []

    def send(self, data: bytes) -> None:
        self.frames.extend(self.parser.feed(data))

    def of(self, ftype):
        return [f.fields for f in self.frames if f.type == ftype]


def _board(*argv):
    clock, wire = Clock(), Wire()
    args = arg_parser().parse_args(['--sample-rate-hz', str(RATE), '--seed', '3', *argv])
    return Board(wire, args, now=clock), clock, wire


def _frame(ftype, *fields):
    return P.Frame(ftype, 0, tuple(fields))


def _arm(board, clock, mode=P.MODE_LOCKSTEP, watchdog=4):
    board.on_frame(_frame(P.ARM, PERIOD_US, mode, watchdog), clock.t)


def _answer(board, clock, k, x=0, y=0):
    board.on_frame(_frame(P.SETPOINT, k, x, y), clock.t)


def test_boot_says_hello_idle_and_refuses_a_wrong_period():
    board, clock, wire = _board()
    assert wire.of(P.HELLO) == [(board.boot_id, 1, P.STATE_IDLE)]
    board.on_frame(_frame(P.ARM, PERIOD_US + 1, P.MODE_LOCKSTEP, 4), clock.t)
    assert board.emu is None and len(wire.of(P.HELLO)) == 2 and not wire.of(P.SAMPLE)


def test_lockstep_steps_once_per_answered_sample_and_resends_a_lost_one():
    board, clock, wire = _board()
    _arm(board, clock)
    assert [s[0] for s in wire.of(P.SAMPLE)] == [0]
    for k in range(1, 2 * COUNTERS_EVERY + 1):
        _answer(board, clock, k, 1000, -1000)
    assert [s[0] for s in wire.of(P.SAMPLE)] == list(range(2 * COUNTERS_EVERY + 1))
    assert len(wire.of(P.COUNTERS)) == 2                     # at 50 and 100
    _answer(board, clock, 50, 1000, -1000)                   # an old sample's: no step
    assert wire.of(P.SAMPLE)[-1][0] == 2 * COUNTERS_EVERY
    clock.t += WIRE_RESEND_S + 0.01                          # the sample was lost: again
    board.emu.poll(True)
    assert [s[0] for s in wire.of(P.SAMPLE)][-2:] == [100, 100]


def test_the_board_core_is_the_emulator_core_bit_for_bit():
    """The same setpoints into the board and into an emulator core of the same plant give
    the same encoder counts at every sample."""
    board, clock, wire = _board()
    x, y = table2_axes()
    emu = Emulator(plant=XYTablePlant(RigParams(x, y, 1.0 / RATE), 3,
                                       tuple(board.args.initial_position)),
                   travel=tuple(board.args.travel_limits), amp=AmplifierStage(timeout_samples=4),
                   mode='lockstep', dt=1.0 / RATE,
                   gate=RunGate(max_samples=0, lag_limit=0, recorder_timeout_s=1.0,
                                start_timeout_s=10.0, created_s=0.0),
                   lockstep_timeout_s=2.0, linger_s=0.0, now=clock, wall_ns=lambda: 0,
                   publish=lambda: out.append(emu.plant.encoder_counts()),
                   diagnostics=lambda: None, log=lambda *_: None)
    out = []
    emu.active = True
    emu.start(0)
    _arm(board, clock)
    for k in range(1, 400):
        u = (int(3000 * (-1) ** (k // 40)), int(-2000 * (-1) ** (k // 70)))
        _answer(board, clock, k, *u)
        emu.setpoint(k, *u, clock.t)
    assert [tuple(s[1:3]) for s in wire.of(P.SAMPLE)] == out


def test_stop_zeroes_the_current_and_rearm_resumes_the_count():
    board, clock, wire = _board()
    _arm(board, clock)
    for k in range(1, 11):
        _answer(board, clock, k, 2000, 2000)
    board.on_frame(_frame(P.STOP), clock.t)
    assert board.state == P.STATE_IDLE and board.amp.applied == (0, 0)
    _answer(board, clock, 11, 2000, 2000)                    # idle: not taken
    assert wire.of(P.SAMPLE)[-1][0] == 10
    _arm(board, clock)
    assert board.state == P.STATE_RUNNING and wire.of(P.SAMPLE)[-1][0] == 10   # k again
    _answer(board, clock, 11)
    assert wire.of(P.SAMPLE)[-1][0] == 11 and board.emu.segment_starts == [0, 11]


def test_an_end_stop_sends_fault_with_its_axis_and_lockstep_goes_on_at_zero_current():
    board, clock, wire = _board('--travel-limits', '0.3', '0.81', '0.3', '1.3')
    _arm(board, clock)
    k = 0
    while not wire.of(P.FAULT) and k < 400:
        k += 1
        _answer(board, clock, k, 6000, 0)                    # push x into its stop at 0.81
    (sample, cause, axes, cx, _cy), = wire.of(P.FAULT)
    assert cause == P.FAULT_TRAVEL_LIMIT and axes == 0b01 and sample == k
    assert wire.of(P.SAMPLE)[-1][3] == 1 and board.state == P.STATE_FAULT
    _answer(board, clock, k + 1, 6000, 0)                    # answered: lockstep goes on
    assert wire.of(P.SAMPLE)[-1][0] == k + 1 and board.amp.applied == (0, 0)


def test_a_silent_controller_trips_the_lockstep_watchdog_and_the_board_runs_free():
    board, clock, wire = _board('--lockstep-timeout-s', '0.5')
    _arm(board, clock)
    _answer(board, clock, 1)
    clock.t += 0.6
    board.emu.poll(True)
    (_, cause, _, _, _), = wire.of(P.FAULT)
    assert cause == P.FAULT_LOCKSTEP_TIMEOUT and board.amp.applied == (0, 0)
    clock.t += 10.5 / RATE                                   # free running on the clock
    board.emu.tick()
    assert [s[0] for s in wire.of(P.SAMPLE)][-10:] == list(range(2, 12))


def test_a_reboot_at_a_sample_stops_sampling_keeps_the_plant_and_says_hello():
    board, clock, wire = _board('--reset-at-sample', '5')
    boot = board.boot_id
    _arm(board, clock, P.MODE_REALTIME)
    clock.t += 8.2 / RATE                                    # 8 instants due; 5 reboots
    board.emu.tick()
    assert [s[0] for s in wire.of(P.SAMPLE)] == [0, 1, 2, 3, 4]
    assert board.emu is None and board.state == P.STATE_IDLE and board.boot_id != boot
    assert wire.of(P.HELLO)[-1] == (board.boot_id, 1, P.STATE_IDLE)
    position = tuple(board.plant.position_m)
    _arm(board, clock, P.MODE_REALTIME)                      # a new boot starts at 0
    assert wire.of(P.SAMPLE)[-1][0] == 0 and tuple(board.plant.position_m) == position


@pytest.mark.parametrize('late', [False, True])
def test_realtime_latches_the_setpoint_that_arrived_by_its_instant(late):
    board, clock, wire = _board()
    _arm(board, clock, P.MODE_REALTIME)
    t1 = board.emu.clock.time_of(1)
    clock.t = t1 + (0.2 if late else -0.2) / RATE
    _answer(board, clock, 1, 5000, 0)
    clock.t = t1 + 0.3 / RATE
    board.emu.tick()
    assert [s[0] for s in wire.of(P.SAMPLE)] == [0, 1]
    assert board.amp.applied == ((0, 0) if late else (5000, 0))
    assert board.amp.counters.missing == int(late)      # (applied from instant 2, late)
