"""The commander guard: one setpoint publisher arms the hardware, anyone else is named."""
from xytable_contract.commander import CommanderGuard, Endpoint

CTRL = Endpoint('/xytable_controller', '01aa')
ROGUE = Endpoint('/rogue', '01bb')
CTRL_RESTARTED = Endpoint('/xytable_controller', '01cc')


def test_it_arms_for_exactly_one_publisher_and_names_the_others():
    g = CommanderGuard('table/setpoint')
    assert g.handshake([]).startswith('0 publishers')
    why = g.handshake([CTRL, ROGUE])
    assert '/rogue (gid 01bb)' in why and '/xytable_controller' in why and not g.armed
    assert g.handshake([CTRL]) is None and g.commander == CTRL


def test_a_second_publisher_while_armed_is_an_intruder_reported_once():
    g = CommanderGuard('table/setpoint')
    g.handshake([CTRL])
    assert g.check_graph([CTRL]) is None
    why = g.check_graph([CTRL, ROGUE])
    assert why.startswith('intruder on table/setpoint: /rogue (gid 01bb)')
    assert g.check_graph([CTRL, ROGUE]) is None and g.intrusions == 1


def test_a_publisher_whose_node_is_not_known_yet_is_waited_for():
    g = CommanderGuard('table/setpoint')
    unknown = Endpoint('_NODE_NAMESPACE_UNKNOWN_/_NODE_NAME_UNKNOWN_', CTRL.gid)
    assert 'not known yet' in g.handshake([unknown]) and not g.armed
    assert g.handshake([CTRL]) is None and g.commander_node == '/xytable_controller'


def test_an_intruder_seen_before_its_node_name_is_named_when_the_name_comes():
    g = CommanderGuard('table/setpoint')
    g.handshake([CTRL])
    unknown = Endpoint('_NODE_NAMESPACE_UNKNOWN_/_NODE_NAME_UNKNOWN_', ROGUE.gid)
    assert g.check_graph([CTRL, unknown]).startswith('intruder on table/setpoint: _NODE')
    assert g.check_graph([CTRL, unknown]) is None
    assert g.check_graph([CTRL, ROGUE]) == 'intruder on table/setpoint identified: /rogue (gid 01bb)'
    assert g.check_graph([CTRL, ROGUE]) is None and g.intruders == {'01bb': '/rogue'}


def test_a_sequence_number_that_does_not_grow_comes_from_another_writer():
    g = CommanderGuard('table/setpoint')
    g.handshake([CTRL])
    for seq in (5, 6, 9):                       # best effort: gaps are fine
        assert g.check_message(seq, list) is None
    why = g.check_message(2, lambda: [CTRL, ROGUE])
    assert why.startswith('intruder on table/setpoint: /rogue (gid 01bb)') and '2 after 9' in why
    assert g.check_message(3, lambda: [CTRL, ROGUE]) is None and g.intrusions == 2   # said once


def test_rearm_needs_the_commander_node_alone_whoever_asks():
    g = CommanderGuard('table/setpoint')
    g.handshake([CTRL])
    assert g.handshake([CTRL, ROGUE], rearm=True) is not None      # the rogue still there
    assert 'not the commander /xytable_controller' in g.handshake([ROGUE], rearm=True)
    assert g.handshake([CTRL_RESTARTED], rearm=True) is None and g.commander == CTRL_RESTARTED
    assert g.check_message(1, list) is None                 # a new writer: a new baseline


def test_it_arms_only_when_the_commander_itself_subscribes_to_the_samples():
    """A count of encoder subscribers can be met by anyone's (a ros2 topic echo, the recorder):
    the start waits for the commander's own subscription."""
    g = CommanderGuard('table/setpoint')
    why = g.handshake([CTRL], listeners=['/xytable_recorder', '/_ros2cli_echo'])
    assert why.startswith('the commander /xytable_controller does not subscribe to the samples')
    assert '/_ros2cli_echo, /xytable_recorder' in why and not g.armed
    assert g.handshake([CTRL], listeners=['/xytable_recorder', '/xytable_controller']) is None
    assert g.commander == CTRL
