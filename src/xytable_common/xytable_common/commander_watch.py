"""The ROS side of the commander guard (xytable_contract.commander), shared by the emulator and
the driver: the setpoint publishers from the graph, and the handshake of a re-activation."""
from __future__ import annotations

from xytable_contract.topics import ENCODER_TOPIC, SETPOINT_TOPIC
from xytable_common.managed import TransitionRefused
from xytable_contract.commander import CommanderGuard, Endpoint, endpoint


def setpoint_publishers(node) -> list[Endpoint]:
    """Every publisher on the node's setpoint topic (node name and GID), from the graph."""
    return [endpoint(i.node_namespace, i.node_name, i.endpoint_gid)
            for i in node.get_publishers_info_by_topic(SETPOINT_TOPIC)]


def sample_listeners(node) -> list[str]:
    """The nodes (fully qualified names) that subscribe to the hardware's encoder samples."""
    return [endpoint(i.node_namespace, i.node_name, i.endpoint_gid).node
            for i in node.get_subscriptions_info_by_topic(ENCODER_TOPIC)]


def commander_handshake(node, guard: CommanderGuard) -> str:
    """A re-activation after a fault (deactivate -> activate) arms only through the commander
    handshake, whoever asks: the commander's node must be the only setpoint publisher.
    :class:`TransitionRefused` names who is in the way."""
    refused = guard.handshake(setpoint_publishers(node), rearm=True)
    if refused:
        raise TransitionRefused(f'{refused}; stop it, then activate again')
    return f'for the commander {guard.commander}'
