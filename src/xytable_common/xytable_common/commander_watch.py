"""The ROS side of the commander guard (xytable_contract.commander), shared by the emulator and
the driver: the setpoint publishers from the graph, and the re-arm service's handshake."""
from __future__ import annotations

from typing import Callable

from xytable_common import contract
from xytable_contract.commander import CommanderGuard, Endpoint, endpoint


def setpoint_publishers(node) -> list[Endpoint]:
    """Every publisher on the node's setpoint topic (node name and GID), from the graph."""
    return [endpoint(i.node_namespace, i.node_name, i.endpoint_gid)
            for i in node.get_publishers_info_by_topic(contract.SETPOINT_TOPIC)]


def rearm_service(node, guard: CommanderGuard, rearm: Callable[[], str]):
    """A ``~/rearm`` (std_srvs/Trigger) handler that re-arms only through the commander
    handshake, whoever calls it; ``rearm()`` clears the fault and says what it did (ValueError:
    it cannot now, and why)."""
    def handle(_request, response):
        refused = guard.handshake(setpoint_publishers(node), rearm=True)
        if refused:
            response.success, response.message = False, f'not re-armed: {refused}'
            node.get_logger().error(response.message)
            return response
        try:
            done = rearm()
        except ValueError as exc:       # the hardware cannot re-arm now (e.g. no board)
            response.success, response.message = False, f'not re-armed: {exc}'
            return response
        response.success = True
        response.message = f'{done} for the commander {guard.commander}'
        node.get_logger().info(response.message)
        return response
    return handle
