"""What both benchmark documents share (pure formatting): strict JSON of the results, the
targets and their verdicts, the provenance line, and the line of a run that failed."""
from __future__ import annotations

import math

from xytable_bringup.bench.runs import error_line


def json_safe(obj):
    """The results with every non-finite number (a figure that could not be measured, such as
    the driver path's latency) as None: strict JSON, which has no NaN."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    return obj


# (result key, comparison, bound, what the target is): BENCHMARKS.md's targets
TARGETS = {
    'headless_rtf_1khz': ('>=', 100.0, '≥ 100×'),
    'lockstep_ratio_200hz': ('>=', 0.70, '≥ 0.70 of the ping-pong'),
    'lockstep_ratio_1khz': ('>=', 0.70, '≥ 0.70 of the ping-pong'),
    'lockstep_rtf_200hz_composed': ('>=', 10.0, 'RTF ≥ 10'),
    'lockstep_rtf_1khz_composed': ('>=', 3.0, 'RTF ≥ 3'),
    'realtime_tracking_ratio_200hz': ('<=', 1.25, '≤ 1.25'),
    'realtime_tracking_ratio_1khz': ('<=', 1.1, '≤ 1.1'),
    'realtime_late_fraction_1khz': ('<', 0.001, 'late < 0.1 %'),
    'realtime_late_missing_fraction_1khz': ('<=', 0.003, 'late + missing ≤ 0.3 %'),
    'realtime_controller_cpu_percent_1khz': ('<=', 20.0, '≤ 20 % of a core'),
    'realtime_tracking_ratio_2khz': ('<=', 1.5, '≤ 1.5'),
    'lockstep_inprocess_ratio_1khz_composed': ('>=', 0.5, '≥ 0.5 of the in-process ping-pong'),
    'controller_handling_ratio': ('<=', 0.3, 'compiled ≤ 0.3 × python'),
    'analyze_s_60s_1khz': ('<', 2.0, '< 2 s for 60 s'),
}


def verdict(value, op: str, bound: float) -> str:
    """'met', 'not met', or 'not measured' (no value: its run failed)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return 'not measured'
    ok = {'>=': value >= bound, '<=': value <= bound, '<': value < bound}[op]
    return 'met' if ok else 'not met'


def target(res: dict, key: str) -> str:
    """'target ≥ 100×: met' for a result key of TARGETS."""
    op, bound, text = TARGETS[key]
    return f'target {text}: {verdict(res.get(key), op, bound)}'


def formatter(res: dict):
    """f(key, fmt): a result formatted, or n/a."""
    def f(key, fmt='{:.1f}'):
        v = res.get(key)
        return 'n/a' if v is None else fmt.format(v)
    return f


def provenance_line(res: dict) -> str:
    return (f'Machine: {res.get("machine")}; {res.get("date")}; command: '
            f'`{res.get("command", "./xytable bench")}` on commit `{res.get("commit", "unknown")}`')


def failed_line(r: dict) -> str:
    """A failed run: why, where its time went, and where its bag was kept."""
    t = r.get('timing') or {}
    parts = [error_line(r.get('error') or r.get('why') or '?')]
    if t.get('setpoint_silence_max') is not None:
        parts.append(f'watchdog peak {t["setpoint_silence_max"]:.0f} samples at instant '
                     f'{t["setpoint_silence_max_at"]:.0f}')
    if t.get('sample_gap_max_us') is not None:
        parts.append(f'controller: longest gap between encoder samples '
                     f'{t["sample_gap_max_us"] / 1e3:.1f} ms (at sample '
                     f'{t["sample_gap_max_at"]:.0f}), longest wait of one in its process '
                     f'{t["take_delay_max_us"] / 1e3:.1f} ms (at sample '
                     f'{t["take_delay_max_at"]:.0f})')
    if r.get('kept_bag'):
        parts.append(f'bag kept in runs/bench-failed/ ({r["kept_bag"].rsplit("/", 1)[-1]})')
    return '; '.join(parts)
