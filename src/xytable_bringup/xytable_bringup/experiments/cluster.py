"""The Dask cluster of ``./xytable sweep`` and ``./xytable study`` (``./xytable dask``):
dask's own scheduler and worker commands, run in this workspace's environment so that they
can import the packages a sweep point needs."""
from __future__ import annotations

import os
import sys


def dask_command(role: str, address: str | None, extra: list[str]) -> list[str]:
    """The argv that starts dask's scheduler or worker with this interpreter; ValueError for
    a worker without a scheduler address."""
    if role == 'scheduler':
        if address:
            extra = [address, *extra]
        args = ['-m', 'distributed.cli.dask_scheduler', *extra]
        if not any(a.startswith('--dashboard') or a == '--no-dashboard' for a in extra):
            args.append('--no-dashboard')       # bokeh is not installed
        return [sys.executable, *args]
    if not address or address.startswith('-'):
        raise ValueError('worker needs the scheduler\'s address, e.g. ./xytable dask worker '
                         'tcp://10.0.0.5:8786 (printed by ./xytable dask scheduler as '
                         '"Scheduler at:")')
    args = ['-m', 'distributed.cli.dask_worker', address, *extra]
    if not any(a.startswith('--nworkers') or a.startswith('--nprocs') for a in extra):
        args += ['--nworkers', str(max(1, os.cpu_count() or 1))]
    if not any(a.startswith('--nthreads') for a in extra):
        args += ['--nthreads', '1']
    if not any(a.startswith('--dashboard') or a == '--no-dashboard' for a in extra):
        args.append('--no-dashboard')
    return [sys.executable, *args]
