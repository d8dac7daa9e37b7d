"""The replay hardware node (``ros2 run xytable_hw_replay replay_node``): a recorded bag's
``table/encoder`` stream behind the hardware contract, open loop.

It is the emulator's node (xytable_hw_sim.sim_node: the lockstep and realtime sample clocks,
the run protocol, the commander handshake, the watchdog, /diagnostics, the lifecycle) with a
:class:`~xytable_hw_replay.replay_plant.ReplayPlant` in the plant's place: sample k's encoder
counts are the bag's sample k, whatever the controller commands. It has no true state, so it
publishes no ``table/truth``. Use it to drive a controller with a recorded stream (a real
rig's, say) and compare what it commands with what the recording's controller did; and as the
worked example of a hardware kind (docs/architecture.md).
"""
from __future__ import annotations

from xytable_common.runner import run_node
from xytable_hw_sim.sim_node import XYTableSimNode

from xytable_hw_replay.params import REPLAY_PARAMS
from xytable_hw_replay.recording import recorded_counts
from xytable_hw_replay.replay_plant import ReplayPlant


class ReplayHardwareNode(XYTableSimNode):
    """The emulator's node with a recorded encoder stream in its plant's place."""

    publishes_truth = False

    def extra_params(self) -> list:
        return list(REPLAY_PARAMS)

    def make_plant(self, rig, seed: int, initial, params: dict) -> ReplayPlant:
        counts = recorded_counts(params['replay_bag'], rig.sample_period_s)
        self.get_logger().info(f'replaying {len(counts)} encoder samples of '
                               f'{params["replay_bag"]}, open loop')
        return ReplayPlant(rig, counts)


def main(args=None) -> int:
    """Entry point of ``ros2 run xytable_hw_replay replay_node``."""
    return run_node(ReplayHardwareNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
