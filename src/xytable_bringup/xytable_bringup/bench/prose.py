"""BENCHMARKS.md's paragraphs (pure formatting): every number and claim computed from the
results of one ``./xytable bench`` invocation."""
from __future__ import annotations

from xytable_bringup.bench.verdicts import formatter, target, TARGETS


def percent(res: dict, key: str, digits: int = 3) -> str:
    """A fraction of the results as a percentage, or n/a."""
    v = res.get(key)
    return 'n/a' if v is None else f'{100 * v:.{digits}f} %'


def _stream_sentence(res: dict) -> str:
    """What the encoder streams of the realtime and lockstep runs of a seed share."""
    out = []
    for key, label in (('200hz', '200 Hz'), ('1khz', '1 kHz')):
        s = res.get(f'realtime_encoder_stream_{key}')
        if not s:
            continue
        if s['identical']:
            out.append(f'at {label} the realtime run\'s encoder stream is the lockstep run\'s, '
                       f'bit for bit ({s["samples"]} samples)')
        else:
            first = s['first_difference']
            out.append(f'at {label} it is the lockstep run\'s up to sample '
                       f'{"the end" if first is None else first - 1} of {s["samples"]}, where the '
                       'two paths part (a late or missing setpoint)')
    return ('Compared sample by sample, ' + '; '.join(out) + '.') if out else ''


def realtime_prose(res: dict) -> str:
    """BENCHMARKS.md's realtime paragraphs, every number and claim from ``res``."""
    f = formatter(res)
    r2, r1 = res.get('realtime_tracking_ratio_200hz'), res.get('realtime_tracking_ratio_1khz')
    tolerated = (r1 is not None and r1 <= TARGETS['realtime_tracking_ratio_1khz'][1])
    lines = [
        f'**Realtime tracking.** Full-adaptive on the wall clock against the same run in '
        f'lockstep: ratio {f("realtime_tracking_ratio_200hz", "{:.2f}")} at 200 Hz '
        f'({target(res, "realtime_tracking_ratio_200hz")}) and '
        f'{f("realtime_tracking_ratio_1khz", "{:.2f}")} at 1 kHz '
        f'({target(res, "realtime_tracking_ratio_1khz")}). ' + _stream_sentence(res)
        + (' Below 1 means realtime happened to end lower: once one setpoint is late the '
           'adaptation takes another path.' if (r2 is not None and r2 < 1.0)
           or (r1 is not None and r1 < 1.0) else ''),
        '',
    ]
    if res.get('realtime_not_on_time_1khz') is not None:
        mismatch = res['realtime_counter_mismatch_1khz']
        lines.append(
            f'**Latency and counters.** From the sample instant t_k to the arrival of setpoint '
            f'k+1: p50 {f("realtime_latency_p50_ms_200hz", "{:.2f}")} / p99 '
            f'{f("realtime_latency_p99_ms_200hz", "{:.2f}")} ms at 200 Hz (a 5 ms period), p50 '
            f'{f("realtime_latency_p50_ms_1khz", "{:.2f}")} / p99 '
            f'{f("realtime_latency_p99_ms_1khz", "{:.2f}")} ms at 1 kHz (a 1 ms period). At 1 kHz '
            f'{res["realtime_not_on_time_1khz"]} instants had no on-time setpoint: '
            f'{res["realtime_latency_over_period_1khz"]} setpoints that arrived after their '
            f'instant and {res["realtime_unanswered_1khz"]} samples the controller never '
            f'answered (it acted on a newer one of a burst, or bridged it), which leaves '
            f'{mismatch} unexplained'
            + (' (instant 0, which has no setpoint by definition).' if mismatch == 1 else
               ' (1 is expected: instant 0, which has no setpoint by definition).')
            + f' Late setpoints at 1 kHz: {percent(res, "realtime_late_fraction_1khz", 2)}, missing '
            f'{percent(res, "realtime_missing_fraction_1khz", 2)} '
            f'({target(res, "realtime_late_fraction_1khz")})'
            + ('; a late setpoint is applied one sample later, which the 1 kHz tracking ratio '
               'shows the loop tolerates.' if tolerated else '.')
            + f' Each sample takes several thread wake-ups (the emulator\'s instant, the DDS '
            f'reception threads, the nodes\' threads, both ways): a SCHED_FIFO thread sleeping '
            f'to 1 kHz instants ran p50 {f("wakeup_p50_us_default", "{:.0f}")} / p99 '
            f'{f("wakeup_p99_us_default", "{:.0f}")} µs late as the OS idles the CPUs, p50 '
            f'{f("wakeup_p50_us_latency0", "{:.0f}")} / p99 {f("wakeup_p99_us_latency0", "{:.0f}")} '
            f'µs with the wake-up latency request the realtime runs hold (`--cpu-latency-us 0`).')
    return '\n'.join(lines)


def recorder_sentence(res: dict) -> str:
    lost = {k: res.get(k) for k in ('lockstep_lost_samples_200hz', 'lockstep_lost_samples_1khz',
                                    'lockstep_lost_samples_200hz_composed',
                                    'lockstep_lost_samples_1khz_composed',
                                    'recorder_lost_samples_200hz', 'recorder_lost_samples_1khz')}
    known = {k: v for k, v in lost.items() if v is not None}
    if not known:
        return '**Recorder.** Not measured (its runs failed).'
    missing = {k: v for k, v in known.items() if v}
    head = (f'**Recorder.** Of the {len(known)} measured runs\' bags, '
            + ('none is missing a published encoder sample' if not missing else
               ', '.join(f'{k} is missing {v}' for k, v in missing.items())) + '.')
    return (head + ' In lockstep the hardware never runs more than `recorder_lag_limit` '
            "samples ahead of the recorder's progress report; in real time every instant is "
            "published (late ones late) and the recorder's reliable subscriptions keep 10,000 "
            'messages per topic between its batches.')


def engine_prose(res: dict) -> str:
    """The compiled engine on the sample path: what it saves and what bounds the rest."""
    g = formatter(res)
    handling, update = (res.get('controller_handling_p50_us_compiled'),
                        res.get('controller_update_in_node_p50_us_compiled'))
    rest = ('' if handling is None or update is None else
            f' The other {handling - update:.0f} µs of a compiled sample\'s handling are the '
            'setpoint\'s publication to its two readers (the emulator and the recorder) and '
            'the node\'s Python around the kernel.')
    return (f'**The compiled engine on the sample path.** The controller update costs '
            f'{g("controller_update_us_compiled", "{:.1f}")} µs a call with `engine: compiled` '
            f'(the default; numba kernels, bit-identical) against '
            f'{g("controller_update_us", "{:.1f}")} µs with `python`. In the node (composed '
            f'lockstep, 1 kHz) the compiled engine answers the usual sample with one kernel '
            f'call from the encoder\'s CDR to the setpoint\'s (`sample_kernel.py`: decoding, '
            f'the input gate\'s conditions, the reference, the safety limits, the law, the '
            f'setpoint), p50 {g("controller_update_in_node_p50_us_compiled", "{:.0f}")} µs, '
            f'where the python engine\'s update alone took p50 '
            f'{g("controller_update_in_node_p50_us_python", "{:.0f}")} µs; a sample\'s handling '
            f'(take → setpoint publish) took p50 '
            f'{g("controller_handling_p50_us_compiled", "{:.0f}")} and '
            f'{g("controller_handling_p50_us_python", "{:.0f}")} µs: ratio '
            f'{g("controller_handling_ratio", "{:.2f}")} ({target(res, "controller_handling_ratio")}).'
            + rest + f' The composed rig ran {g("lockstep_samples_per_s_1khz_composed", "{:.0f}")} '
            f'samples/s at 1 kHz, {g("lockstep_inprocess_ratio_1khz_composed", "{:.2f}")} of two '
            f'nodes\' ping-pong in one process '
            f'({g("pingpong_inprocess_steps_per_s", "{:.0f}")} steps/s, '
            f'{target(res, "lockstep_inprocess_ratio_1khz_composed")}): each sample also carries '
            'the emulator\'s step and its three messages, the state, the recorder and the '
            'reference.' + rounds_prose(res))


def rounds_prose(res: dict) -> str:
    """How the two ratios above were taken (bench/composed.py)."""
    rounds = res.get('composed_rounds') or []
    if not rounds:
        return ''
    ratios = ', '.join(f'{r["ratio"]:.2f}' for r in rounds)
    handling = ', '.join(f'{r["handling_ratio"]:.2f}' for r in rounds)
    return (f' Both ratios are medians of {len(rounds)} interleaved rounds (each: the '
            'in-process ping-pong, then the composed run with each controller engine, back to '
            'back, so that a ratio\'s two figures are measured under the same load of the '
            'host): the lockstep ratio of each round '
            f'{ratios}, the handling ratio {handling}.')
