"""Real-time scheduling of a process from its environment (pure: no rclpy), for the nodes
and for the emulated board, which is not a ROS node."""
from __future__ import annotations

import os
import sys


def apply_realtime_scheduling() -> str:
    """Real-time scheduling of this process from the environment, before rclpy starts.

    ``XYTABLE_RT_PRIORITY=N`` (1..99) selects SCHED_FIFO at priority N and
    ``XYTABLE_CPU=C`` pins the process to CPU C, as ``chrt -f N taskset -c C`` would. Applied
    before ``rclpy.init()`` so that the DDS threads created afterwards inherit it. Where the OS
    refuses (no privilege, no such CPU) the node runs on with a warning. Returns what was done.
    """
    done = []
    cpu = os.environ.get('XYTABLE_CPU', '')
    if cpu:
        try:
            os.sched_setaffinity(0, {int(cpu)})
            done.append(f'pinned to CPU {cpu}')
        except (OSError, ValueError) as exc:
            print(f'[WARN] XYTABLE_CPU={cpu}: not pinned ({exc})', file=sys.stderr, flush=True)
    prio = os.environ.get('XYTABLE_RT_PRIORITY', '')
    if prio:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(prio)))
            done.append(f'SCHED_FIFO priority {prio}')
        except (OSError, ValueError, AttributeError) as exc:
            print(f'[WARN] XYTABLE_RT_PRIORITY={prio}: normal scheduling ({exc}); run as root '
                  'or give the user an rtprio limit', file=sys.stderr, flush=True)
    return ', '.join(done)
