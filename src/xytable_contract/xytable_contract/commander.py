"""One commander for the amplifiers (pure: no rclpy; the node passes in what the ROS graph and
each setpoint's message info say).

The hardware (emulator or driver) takes setpoints from one publisher only: the single
publisher on ``table/setpoint`` when it arms (the commander: its node and endpoint GID).

- Arming: exactly one setpoint publisher. Two or more and the hardware does not arm; it
  names them.
- While armed, two checks:
  - the graph: any other publisher on ``table/setpoint`` is an intruder;
  - each setpoint's DDS publication sequence number: one writer's numbers only grow, so a
    number that does not grow comes from another writer.
  Either latches a fault that names the intruder.
- Re-arming after a fault (the hardware's deactivate -> activate) repeats the handshake,
  whoever asks. The commander's node must be the only setpoint publisher again. It may have been restarted,
  with a new GID: the node's name is what is kept from the first arming. No caller can
  re-arm the hardware for itself alone.

This guards against mistakes on one host: a second controller left running, a test script,
a replay of a bag onto the live topics. It is not security: a process that takes the
commander's name, or that publishes before the commander exists, is not detected. For that,
see docs/security.md (SROS2 access control on a full ROS install).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable


@dataclass(frozen=True)
class Endpoint:
    """A publisher on the setpoint topic, as the ROS graph reports it."""

    node: str          # fully qualified node name, e.g. /xytable_controller
    gid: str           # the endpoint's GID, hex

    def __str__(self) -> str:
        return f'{self.node} (gid {self.gid})'


def endpoint(namespace: str, name: str, gid) -> Endpoint:
    """An Endpoint from rclpy's TopicEndpointInfo fields."""
    ns = namespace if namespace.endswith('/') else namespace + '/'
    return Endpoint(ns + name, bytes(gid).hex())


_UNKNOWN = '_NODE_NAME_UNKNOWN_'      # rmw's name for an endpoint whose node is not known yet


def _known_name(node: str) -> bool:
    return _UNKNOWN not in node


def _known(p: Endpoint) -> bool:
    return _known_name(p.node)


class CommanderGuard:
    """The commander of one hardware node, and the checks against anyone else."""

    def __init__(self, topic: str) -> None:
        self.topic = topic
        self.commander: Endpoint | None = None
        self.commander_node = ''          # kept over a fault: who may re-arm
        self._last_seq: int | None = None
        self.intrusions = 0
        self.intruders: dict[str, str] = {}   # gid -> node of every intruder seen
        self._tripped = False             # an intrusion was reported since the handshake

    @property
    def armed(self) -> bool:
        return self.commander is not None

    def handshake(self, publishers: list[Endpoint], rearm: bool = False,
                  listeners: list[str] | None = None) -> str | None:
        """Arm with the one publisher there is. Returns None when armed, else why not.

        Re-arming (``rearm``, after a fault): the publisher must be the first commander's
        node. A publisher whose node's name the graph does not know yet waits for it.
        ``listeners``, the nodes that subscribe to the hardware's samples (the start): the
        commander's node must be one of them, so that another subscriber (a ``ros2 topic
        echo``, a recorder) cannot stand in for the controller the hardware waits for."""
        if len(publishers) != 1:
            return (f'{len(publishers)} publishers on {self.topic}' +
                    (f' ({", ".join(map(str, publishers))})' if publishers else '') +
                    '; the hardware arms for exactly one commander')
        pub = publishers[0]
        if not _known(pub):
            return f'the node of the publisher on {self.topic} (gid {pub.gid}) is not known yet'
        if rearm and self.commander_node and pub.node != self.commander_node:
            return (f'the only publisher on {self.topic} is {pub}, not the commander '
                    f'{self.commander_node} the hardware was armed for')
        if listeners is not None and pub.node not in listeners:
            return (f'the commander {pub.node} does not subscribe to the samples yet (their '
                    f'subscribers: {", ".join(sorted(set(listeners))) or "none"})')
        self._last_seq = None             # the baseline is the next setpoint's
        self._tripped = False
        self.commander, self.commander_node = pub, pub.node
        return None

    def disarm(self) -> None:
        """A fault: no commander until the handshake is repeated."""
        self.commander = None

    def check_graph(self, publishers: list[Endpoint]) -> str | None:
        """While armed: the intrusion message if another publisher is on the topic. Each
        intruder is named once, and again once its node's name is known (the graph can
        report an endpoint before the node's name arrives: rmw's _NODE_NAME_UNKNOWN_)."""
        if self.commander is None:
            return None
        others = [p for p in publishers if p.gid != self.commander.gid]
        new = [p for p in others if p.gid not in self.intruders]
        named = [p for p in others if p.gid in self.intruders and _known(p)
                 and not _known_name(self.intruders[p.gid])]
        for p in others:
            if p.gid not in self.intruders or _known(p):
                self.intruders[p.gid] = p.node
        if new:
            self.intrusions += 1
            self._tripped = True
            return (f'intruder on {self.topic}: {", ".join(map(str, new))} publishes setpoints '
                    f'beside the commander {self.commander}')
        if named:
            return f'intruder on {self.topic} identified: {", ".join(map(str, named))}'
        return None

    def check_message(self, publication_seq: int | None,
                      publishers: Callable[[], list[Endpoint]]) -> str | None:
        """While armed, for each setpoint: the intrusion message if its publication sequence
        number is not above the commander's last one (another writer sent it), naming the
        other publishers the graph shows (``publishers()``, asked only then). Said once; the
        rest are counted."""
        if self.commander is None or publication_seq is None:
            return None
        last = self._last_seq
        if last is None or publication_seq > last:
            self._last_seq = publication_seq
            return None
        self.intrusions += 1
        if self._tripped:
            return None
        self._tripped = True
        others = [p for p in publishers() if p.gid != self.commander.gid]
        for p in others:
            self.intruders[p.gid] = p.node
        who = ', '.join(map(str, others)) or 'a writer the graph does not show yet'
        return (f'intruder on {self.topic}: {who} (a setpoint with publication sequence number '
                f'{publication_seq} after {last} from the commander {self.commander})')
