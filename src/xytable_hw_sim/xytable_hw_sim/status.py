"""The emulator's /diagnostics report, built from its state (pure: no rclpy): level, message
and the key/values of the contract (docs/hardware_contract.md), with the timing statistics."""
from __future__ import annotations

import numpy as np

from xytable_hw_sim.sample_clock import percentiles_of

OK, WARN, ERROR = 0, 1, 2        # diagnostic_msgs/DiagnosticStatus levels


def hardware_status(amp, clock, plant, *, sample: int, max_samples: int, mode: str, dt: float,
                    started: bool, finished: bool) -> tuple[int, str, dict]:
    """(level, message, values) of the amplifiers' status."""
    c = amp.counters
    level = ERROR if amp.fault else (WARN if (c.late or c.missing or c.rejected or clock.overruns)
                                     else OK)
    if finished:
        message = 'finished'
    elif amp.fault:
        message = f'FAULT latched: {amp.fault_reason}'
    elif not started:
        message = 'waiting for the graph'
    else:
        message = 'running'
    values = {
        'sample': sample, 'max_samples': max_samples, 'clock_mode': mode,
        'sample_rate_hz': f'{1.0 / dt:g}', 'samples': c.samples, 'on_time': c.on_time,
        'late': c.late, 'missing': c.missing, 'saturated': plant.saturation_count,
        'rejected': c.rejected, 'rejected_stale': c.rejected_stale,
        'rejected_wrong_sample': c.rejected_wrong_sample,
        'rejected_range': c.rejected_range, 'rejected_faulted': c.rejected_faulted,
        'overruns': clock.overruns, 'faults': c.faults, 'fault': amp.fault,
        'fault_reason': amp.fault_reason,
        'applied_x_da': amp.applied[0], 'applied_y_da': amp.applied[1],
        'setpoint_silence_max': amp.silence_max, 'setpoint_silence_max_at': amp.silence_max_at,
    }
    return level, message, values


def timing_stats(tick_times, clock, latencies, dt: float, window: int | None = None) -> dict:
    """Sample-timer jitter, sampling lateness and encoder->setpoint latency [us].

    Realtime latency runs from the sample instant t_k to the arrival of setpoint k+1: a
    setpoint is on time exactly when its latency is below one period, so
    ``latency_over_period`` agrees with the late and missing counters.
    """
    out = {}
    if len(tick_times) > 2:
        ticks = np.frombuffer(tick_times)
        jitter = np.abs(np.diff(ticks if window is None else ticks[-window:]) - dt) * 1e6
        out.update(period_jitter_p50_us=f'{np.percentile(jitter, 50):.1f}',
                   period_jitter_p99_us=f'{np.percentile(jitter, 99):.1f}',
                   period_jitter_max_us=f'{jitter.max():.1f}')
    if len(clock.lateness_s):
        p50, p99 = clock.lateness_percentiles_s(50, 99, window=window)
        out.update(lateness_p50_us=f'{p50 * 1e6:.1f}', lateness_p99_us=f'{p99 * 1e6:.1f}',
                   lateness_max_us=f'{clock.max_lateness_s * 1e6:.1f}',
                   lateness_max_at=clock.max_lateness_instant)
    if len(latencies):
        p50, p99, p100 = percentiles_of(latencies, 50, 99, 100, window=window)
        over = int(np.count_nonzero(np.frombuffer(latencies) > dt))
        out.update(latency_p50_us=f'{p50 * 1e6:.1f}', latency_p99_us=f'{p99 * 1e6:.1f}',
                   latency_max_us=f'{p100 * 1e6:.1f}', latency_count=len(latencies),
                   latency_over_period=over)
    return out
