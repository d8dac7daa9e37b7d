"""The hardware kinds a run can drive, one entry each (pure: no rclpy).

Every kind is a node named ``xytable_hw_sim`` (xytable_contract.codes.HARDWARE_NODE) that keeps
the hardware contract: ``table/encoder`` out, ``table/setpoint`` in, the run protocol, the
lockstep and realtime sample clocks, /diagnostics. What differs between kinds is said here and
nowhere else: the CLI's ``--hardware`` choices, the process list, the rig container, the launch
file, the supervisor and the bench read this table.

Adding a kind is one entry and its package (docs/architecture.md walks through one).
"""
from __future__ import annotations

from dataclasses import dataclass
import importlib

# The hardware's slot in a run: its process label, its log file (<label>.log), its key in the
# CPU report, whatever kind fills it.
HARDWARE_LABEL = 'hardware'


@dataclass(frozen=True)
class HardwareKind:
    """One kind of hardware node."""

    name: str           # --hardware NAME, hardware:=NAME, the rig container's --nodes label
    package: str        # its ROS package
    executable: str     # ros2 run PACKAGE EXECUTABLE
    node_class: str     # 'module:Class' of the node, for the rig container
    schema: str         # 'module:function' giving the node's typed parameters (Param list)
    board: bool         # it talks to a board through a port: --port, or else ./xytable run
    #                     starts an emulated board on a pseudo-terminal and passes its path
    truth: bool         # it publishes table/truth (the emulated table's true state)
    summary: str        # one line for --help
    check: str = ''     # 'module:function' checking the node's merged parameters (a dict,
    #                     which it may complete) before any process starts: ValueError naming
    #                     the parameter and the fix

    def load_node_class(self) -> type:
        return resolve(self.node_class)

    def own_schema(self) -> list:
        """The node's own typed parameters (xytable_contract.params.Param)."""
        return resolve(self.schema)()

    def check_params(self, params: dict) -> None:
        """The kind's own checks of its merged parameters (ValueError), if it has any."""
        if self.check:
            resolve(self.check)(params)


def resolve(target: str):
    """The object a ``'module:name'`` string names (imported on demand)."""
    module, name = target.split(':')
    return getattr(importlib.import_module(module), name)


EMULATOR = HardwareKind(
    name='emulator', package='xytable_hw_sim', executable='sim_node',
    node_class='xytable_hw_sim.sim_node:XYTableSimNode',
    schema='xytable_hw_sim.params:emulator_schema', board=False, truth=True,
    summary='the emulated rig (sim_node)')
DRIVER = HardwareKind(
    name='driver', package='xytable_driver', executable='driver_node',
    node_class='xytable_driver.driver_node:DriverNode',
    schema='xytable_driver.params:driver_schema', board=True, truth=False,
    summary='driver_node and a board on --port (default: an emulated board on a pty)')
RECORDED = HardwareKind(
    name='recorded', package='xytable_hw_replay', executable='replay_node',
    node_class='xytable_hw_replay.replay_node:ReplayHardwareNode',
    schema='xytable_hw_replay.params:replay_schema', board=False, truth=False,
    summary="a recorded bag's encoder stream, open loop (--set hw_sim.replay_bag=BAG)",
    check='xytable_hw_replay.recording:check_params')

KINDS: dict[str, HardwareKind] = {k.name: k for k in (EMULATOR, DRIVER, RECORDED)}
DEFAULT = EMULATOR.name


def names() -> tuple[str, ...]:
    return tuple(KINDS)


def choices_text() -> str:
    """'emulator | driver | ...', for messages."""
    return ' | '.join(KINDS)


def help_text() -> str:
    """The kinds with their summaries, for --help."""
    return '; '.join(f'{k.name}: {k.summary}' for k in KINDS.values())


def hardware_kind(name: str) -> HardwareKind:
    """The kind called ``name``; ValueError naming the known ones."""
    try:
        return KINDS[name]
    except KeyError:
        raise ValueError(f'--hardware {name!r}: allowed {choices_text()}') from None


def board_kinds() -> str:
    """The kinds that take a --port, for messages."""
    return ' | '.join(k.name for k in KINDS.values() if k.board)
