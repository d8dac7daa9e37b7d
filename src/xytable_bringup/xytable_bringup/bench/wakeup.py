"""How late a sleeping real-time thread runs on this machine (a cyclictest in Python): the
floor under every wake-up of the sample loop.

``python -m xytable_bringup.bench.wakeup N PERIOD_US LATENCY_US PRIORITY`` sleeps to N instants
PERIOD_US apart and prints one JSON line: how late it ran [us], p50 / p99 / p99.9 / max.
LATENCY_US >= 0 holds that CPU wake-up latency request while it measures (-1: none);
PRIORITY > 0 runs it SCHED_FIFO (0: normal). Where the OS refuses either, the JSON says so.
"""
from __future__ import annotations

import json
import os
import sys
import time


def measure(n: int, period_s: float, latency_us: int, priority: int) -> dict:
    """Sleep to ``n`` instants ``period_s`` apart; the lateness percentiles [us]."""
    import numpy as np
    from xytable_common.scheduling import request_cpu_latency
    got = {'latency_request': bool(request_cpu_latency(latency_us)) if latency_us >= 0
           else False, 'fifo': False}
    if priority > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
            got['fifo'] = True
        except (OSError, AttributeError):
            pass
    late = np.empty(n)
    start = time.monotonic() + 0.01
    for i in range(n):
        t = start + i * period_s
        ahead = t - time.monotonic()
        if ahead > 0:
            time.sleep(ahead)
        late[i] = time.monotonic() - t
    late *= 1e6
    return dict(got, samples=n, p50_us=float(np.percentile(late, 50)),
                p99_us=float(np.percentile(late, 99)),
                p999_us=float(np.percentile(late, 99.9)), max_us=float(late.max()))


if __name__ == '__main__':
    print(json.dumps(measure(int(sys.argv[1]), float(sys.argv[2]) * 1e-6, int(sys.argv[3]),
                             int(sys.argv[4]))))
