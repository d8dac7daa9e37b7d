"""The controller node with the compiled engine's nominal sample against the python engine's
node (the reference, which always takes the general path): one scripted run of encoder
messages with repeats, a step back, gaps bridged and too long, a fault and the re-entry after
it, another sample period, a malformed message, missing and non-finite reference, a live
retune and a safety trip; the same setpoint and state messages, byte for byte, and the same
counters."""
import dataclasses
import math

import pytest

ENCODER_FRAME = 'table'
PERIOD_NS = 1_000_000


class _Recorded:
    """A publisher's stand-in that keeps the serialised messages (this test isolates the
    node's sample path; the publishers themselves are rclpy's)."""

    def __init__(self) -> None:
        self.sent = []
        self.handle = self

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def publish_raw(self, data: bytes) -> None:
        self.sent.append(bytes(data))

    def publish(self, msg) -> None:
        from rclpy.serialization import serialize_message
        self.sent.append(msg if isinstance(msg, bytes) else serialize_message(msg))


def _script(ctl):
    """[(what, argument)]: reference chunks ('ref', CDR), encoder messages ('enc', CDR),
    parameter changes ('set', (name, value))."""
    from xytable_common.cdr import CdrLayout
    from xytable_control import conversions
    from xytable_control.trajectory import reference_at, TrajectoryParams
    enc = (CdrLayout().add('i').add('I').add_string(ENCODER_FRAME).add('Q').add('I')
           .add('i', 2).add('B'))
    p = TrajectoryParams()
    points = [reference_at(p, k * 1e-3) for k in range(3000)]
    points[1500] = dataclasses.replace(points[1500], velocity=(math.nan, 0.0))
    cal = ctl._cfg.calibration

    def sample(k, status=0, period=PERIOD_NS, off=0):
        q = points[min(k, len(points) - 1)].position
        c = [int(round((q[a] - cal[a].encoder_offset_m) / cal[a].encoder_scale_m_per_count))
             for a in (0, 1)]
        c[0] += off + int(30 * math.sin(k / 40))     # off the reference: the law works
        return ('enc', enc.pack(k // 1000, (k % 1000) * 1_000_000, k, period, c[0], c[1],
                                status))

    def chunk(first, last):
        return ('ref', conversions.reference_chunk_cdr(first, points[first:last], PERIOD_NS,
                                                       len(points), 0, 'xytable'))

    steps = [chunk(0, 1200)]
    steps += [sample(k) for k in range(0, 200)]
    steps += [sample(199), sample(150)]                          # a repeat, a step back
    steps += [sample(k) for k in range(202, 260)]                # 2 missing: bridged
    steps += [sample(k) for k in range(270, 300)]                # 9 missing: held
    steps += [sample(k, status=1) for k in range(300, 306)]      # a fault: zero current
    steps += [sample(k) for k in range(306, 900)]                # the re-entry, then nominal
    steps += [sample(900, period=2 * PERIOD_NS)]                 # another period: held
    steps += [('enc', b'\x00\x01\x00\x00\x01\x02')]              # malformed: dropped
    steps += [sample(k) for k in range(901, 1000)]
    steps += [('set', ('omega_c_rad_s', 2.0 * ctl._cfg.omega_c_rad_s))]
    steps += [sample(k) for k in range(1000, 1300)]              # beyond the first chunk
    steps += [chunk(1200, 2000)]
    steps += [sample(k) for k in range(1300, 1700)]              # 1500: NaN reference
    steps += [sample(1700, off=10 ** 5)]                         # off the travel limits
    steps += [sample(k) for k in range(1701, 1710)]              # tripped: no more commands
    return steps


def _run(engine: str, domain: int, clock_mode: str = 'lockstep') -> dict:
    import rclpy
    from rclpy.parameter import Parameter
    rclpy.init(args=['--ros-args', '-p', f'engine:={engine}', '-p', 'sample_rate_hz:=1000.0',
                     '-p', 'reference_wait_s:=0.0', '-p', f'clock_mode:={clock_mode}'],
               domain_id=domain)
    try:
        from xytable_control.controller_node import ControllerNode
        node = ControllerNode()
        node._sp_pub, node._state_pub = _Recorded(), _Recorded()
        for what, arg in _script(node):
            if what == 'ref':
                node._on_reference(arg)
            elif what == 'enc':
                node._on_taken([(arg, None)])
            else:
                node.set_parameters([Parameter(arg[0], value=arg[1])])
        held = len(node._states)           # realtime: the last batch of states, not out yet
        node.flush_states()
        result = {'setpoints': node._sp_pub.sent, 'states': node._state_pub.sent, 'held': held,
                  'gate': dict(node._gate.counts), 'counts': dict(node.counts),
                  'trip': node._safety.trip, 'rejoins': list(node._rejoin.started)}
        node.destroy_node()
        return result
    finally:
        rclpy.shutdown()


def test_the_nominal_sample_gives_the_python_engines_messages(ros_env):
    from xytable_control.compiled import numba_available
    if not numba_available():
        pytest.skip('numba is not installed')
    domain = int(ros_env['ROS_DOMAIN_ID'])
    ref, fast = _run('python', domain), _run('compiled', domain)
    assert len(ref['setpoints']) > 1500 and len(ref['states']) > 1500
    assert fast['setpoints'] == ref['setpoints']
    assert fast['states'] == ref['states']
    nominal = fast['counts'].pop('nominal_samples')
    assert ref['counts'].pop('nominal_samples') == 0
    assert nominal > 1000                # most samples: the compiled nominal sample
    assert fast['gate'] == ref['gate'] and fast['counts'] == ref['counts']
    assert fast['trip'] == ref['trip'] and 'travel limit' in ref['trip']
    assert fast['rejoins'] == ref['rejoins'] == [306]
    gate = ref['gate']
    assert gate['resends'] == 1 and gate['backwards'] == 1 and gate['bridged'] == 12
    assert gate['long_gaps'] == 1 and gate['hardware_fault'] == 6
    assert gate['period_mismatch'] == 1 and gate['malformed'] == 1
    assert gate['missing_reference'] >= 1
    assert fast['held'] == ref['held'] == 0          # lockstep: every state at once


def test_in_realtime_the_states_go_out_in_batches_and_all_of_them(ros_env):
    """Realtime: the nominal samples' states are held for a batch (STATE_BATCH_S, 10 at
    1 kHz) and the rest at once; flushed, the same messages as lockstep's."""
    from xytable_control.compiled import numba_available
    if not numba_available():
        pytest.skip('numba is not installed')
    domain = int(ros_env['ROS_DOMAIN_ID'])
    ref, rt = _run('python', domain), _run('compiled', domain, 'realtime')
    assert 0 < rt['held'] < 10
    assert rt['states'] == ref['states'] and rt['setpoints'] == ref['setpoints']
