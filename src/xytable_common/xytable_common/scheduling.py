"""Real-time scheduling of a process from its environment (pure: no rclpy), for the nodes
and for the emulated board, which is not a ROS node."""
from __future__ import annotations

import os
import struct
import sys

#: The kernel's PM QoS interface: while a process holds it open with a value written, no CPU
#: enters an idle state whose exit latency exceeds that value [us] (what cyclictest does).
CPU_DMA_LATENCY_DEVICE = '/dev/cpu_dma_latency'

# The open request: the kernel drops it when the file is closed, so it lives as long as the
# process (one per process; a second call replaces it).
_latency_request: list[int] = []


def request_cpu_latency(us: int, device: str | None = None) -> str:
    """Ask the kernel to keep every CPU out of idle states slower to leave than ``us``
    microseconds, for the life of this process; returns what was done ('' when refused,
    with a warning naming the cause).

    Why: a CPU that idles in a deep state (on a VM: halted, the hypervisor's to wake) takes
    tens to hundreds of microseconds to run a thread that was woken: measured here at 1 kHz,
    a sleeping SCHED_FIFO thread woke 80-110 us late at the median and 300 us at p99; with 0
    us requested, 20 us and 70-90 us. The sample loop has several such wake-ups per sample
    (the emulator's instant, the DDS reception thread and the node's thread, both ways).
    The cost: idle CPUs poll instead of sleeping (power, and on a VM the host's CPU).
    """
    if us < 0:
        raise ValueError(f'cpu latency {us} us: must be >= 0')
    device = device or CPU_DMA_LATENCY_DEVICE
    try:
        fd = os.open(device, os.O_WRONLY)
    except OSError as exc:
        print(f'[WARN] XYTABLE_CPU_LATENCY_US={us}: {device} not opened ({exc.strerror}); '
              'the CPUs may idle in deep states (slower wake-ups). Run as root or give the '
              f'user write access to {device}', file=sys.stderr, flush=True)
        return ''
    try:
        os.write(fd, struct.pack('i', int(us)))
    except OSError as exc:
        os.close(fd)
        print(f'[WARN] XYTABLE_CPU_LATENCY_US={us}: not accepted by {device} ({exc.strerror})',
              file=sys.stderr, flush=True)
        return ''
    release_cpu_latency()
    _latency_request.append(fd)
    return f'CPU wake-up latency <= {us} us ({device})'


def held_cpu_latency() -> int | None:
    """The file descriptor of the request this process holds, None without one."""
    return _latency_request[0] if _latency_request else None


def release_cpu_latency() -> None:
    """Drop the request (the kernel lets the CPUs idle as before)."""
    while _latency_request:
        os.close(_latency_request.pop())


def apply_realtime_scheduling() -> str:
    """Real-time scheduling of this process from the environment, before rclpy starts.

    ``XYTABLE_RT_PRIORITY=N`` (1..99) selects SCHED_FIFO at priority N and
    ``XYTABLE_CPU=C`` pins the process to CPU C, as ``chrt -f N taskset -c C`` would.
    ``XYTABLE_CPU_LATENCY_US=U`` keeps the CPUs out of idle states slower than U us to leave
    while the process runs (:func:`request_cpu_latency`). Applied before ``rclpy.init()`` so
    that the DDS threads created afterwards inherit it. Where the OS refuses (no privilege,
    no such CPU) the node runs on with a warning. Returns what was done.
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
    latency = os.environ.get('XYTABLE_CPU_LATENCY_US', '')
    if latency:
        try:
            us = int(latency)
        except ValueError:
            us = -1
        if us < 0:
            print(f'[WARN] XYTABLE_CPU_LATENCY_US={latency}: not a number of microseconds '
                  '>= 0; the CPUs idle as the OS chooses', file=sys.stderr, flush=True)
        else:
            got = request_cpu_latency(us)
            if got:
                done.append(got)
    return ', '.join(done)
