"""The rig's nodes composed in one process on one executor
(``ros2 run xytable_bringup rig_container``; ``./xytable run --compose``).

The Python counterpart of a component container: the recorder, the trajectory, the
controller and the hardware (a kind of :mod:`hardware_kinds`) are node objects in one rclpy
context, their sample paths (:class:`xytable_common.hot_path.HotPath`) served together in one
thread, everything else by one SingleThreadedExecutor between samples. The topics, QoS and
bags are those of the multi-process graph, so an outside ``ros2 topic echo`` or a separate
recorder sees everything; in lockstep the results are bit-identical to it for the same seed.

Usage::

    rig_container [--nodes recorder,trajectory,controller,emulator] --ros-args \\
        --params-file recorder.yaml --params-file controller.yaml ...

Each node takes its section of the parameter files (they are keyed by node name). Node-scoped
remaps (``-r xytable_controller:table/setpoint:=table/setpoint_raw``) reach one node only.
Nodes are built in the order given and stopped in the reverse order: the hardware first (zero
current), the recorder last (it writes what the others published and closes the bag).
"""
from __future__ import annotations

import argparse
import os
import sys

from xytable_bringup.graph.hardware_kinds import DEFAULT as DEFAULT_HARDWARE, KINDS, resolve

# label -> 'module:Class'; the hardware's label is its kind's name (hardware_kinds)
NODES = {
    'recorder': 'xytable_bag.recorder_node:RecorderNode',
    'trajectory': 'xytable_control.trajectory_node:TrajectoryNode',
    'controller': 'xytable_control.controller_node:ControllerNode',
    **{kind.name: kind.node_class for kind in KINDS.values()},
}
DEFAULT_NODES = ('recorder', 'trajectory', 'controller', DEFAULT_HARDWARE)


def node_classes(labels: list[str]) -> list:
    """The node classes for these labels, in order; ValueError naming an unknown one."""
    unknown = [label for label in labels if label not in NODES]
    if unknown:
        raise ValueError(f'unknown node(s) {unknown}; known: {", ".join(NODES)}')
    hardware = [label for label in labels if label in KINDS]
    if len(hardware) > 1:
        raise ValueError(f'compose one hardware, not {" and ".join(hardware)} (they are the '
                         'same node, xytable_hw_sim)')
    return [resolve(NODES[label]) for label in labels]


# set to a file path: the composed run is profiled (cProfile) and its stats written there
PROFILE_ENV = 'XYTABLE_PROFILE'


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``ros2 run xytable_bringup rig_container``."""
    argv = list(sys.argv[1:] if argv is None else argv)
    split = argv.index('--ros-args') if '--ros-args' in argv else len(argv)
    ours, ros = argv[:split], argv[split:]
    ap = argparse.ArgumentParser(prog='rig_container', description=__doc__.split('\n\n')[0])
    ap.add_argument('--nodes', default=','.join(DEFAULT_NODES),
                    help='comma-separated, in start order (default: %(default)s)')
    opts = ap.parse_args(ours)
    try:
        classes = node_classes([n for n in opts.nodes.split(',') if n])
    except ValueError as exc:
        print(f'[ERROR] rig_container --nodes {opts.nodes}: {exc}', file=sys.stderr)
        return 2
    from xytable_common.runner import run_nodes
    profile = os.environ.get(PROFILE_ENV)
    if not profile:
        return run_nodes(classes, [sys.argv[0], *ros])
    import cProfile                      # a profile of the whole composed run, for the bench
    profiler = cProfile.Profile()
    try:
        return profiler.runcall(run_nodes, classes, [sys.argv[0], *ros])
    finally:
        profiler.dump_stats(profile)


if __name__ == '__main__':
    raise SystemExit(main())
