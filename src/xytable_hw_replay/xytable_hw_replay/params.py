"""The replay hardware's typed parameter schema (pure: no rclpy): the emulator's (the sample
clocks, the run protocol, the travel limits and the encoder scale it converts counts with) and
the bag it replays."""
from __future__ import annotations

from xytable_contract.params import Param
from xytable_hw_sim.params import emulator_schema

REPLAY_PARAMS: list[Param] = [
    Param('replay_bag', '', "the bag whose table/encoder stream is replayed, sample k's counts "
          'at sample k (a bag directory or .mcap file of ./xytable run)'),
]


def replay_schema() -> list[Param]:
    """Every parameter of the replay node."""
    return [*emulator_schema(), *REPLAY_PARAMS]
