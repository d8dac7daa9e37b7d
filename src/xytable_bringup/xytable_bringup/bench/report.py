"""BENCHMARKS.md from the results of one ``./xytable bench`` invocation: tables, targets with
their verdicts, and prose whose every number and claim is computed from those results (the
realtime study's document: :mod:`study_report`)."""
from __future__ import annotations

from xytable_bringup.bench.prose import engine_prose, percent, realtime_prose, recorder_sentence
from xytable_bringup.bench.verdicts import failed_line, formatter, provenance_line, target
from xytable_bringup.graph.hardware_kinds import HARDWARE_LABEL
from xytable_common.transport import HEARTBEAT_PERIOD_S


def markdown(res: dict) -> str:
    """The BENCHMARKS.md table (with its provenance line)."""
    f = formatter(res)
    rows = _speed_rows(res, f) + _realtime_rows(res, f) + _bag_rows(res, f)
    lines = [provenance_line(res), '', '| measurement | result | note / target |',
             '|---|---|---|']
    lines += [f'| {a} | {b} | {c} |' for a, b, c in rows]
    return '\n'.join(lines)


def _speed_rows(res: dict, f) -> list[tuple[str, str, str]]:
    """Cores and headless, then the graph's rows."""
    return [
        ('cores: plant step (both axes)', f'{f("plant_step_us", "{:.1f}")} µs python / '
         f'{f("plant_step_us_compiled", "{:.1f}")} µs compiled', 'the Appendix model, exact'),
        ('cores: an emulator sample\'s plant work (step, end stops, encoder and truth CDR)',
         f'{f("emulator_sample_us", "{:.1f}")} µs python / '
         f'{f("emulator_sample_us_compiled", "{:.1f}")} µs compiled (the default)',
         f'bit-identical; first call (compile or cache load, at configure) '
         f'{f("emulator_compiled_first_call_s", "{:.2f}")} s'),
        ('cores: plant step with every rig effect on (--plant rig), 1 kHz / 200 Hz',
         f'{f("plant_step_rig_us_1khz", "{:.1f}")} / {f("plant_step_rig_us_200hz", "{:.1f}")} µs',
         f'{f("plant_substeps_rig_1khz", "{:.0f}")} / {f("plant_substeps_rig_200hz", "{:.0f}")} '
         'sub-steps a sample'),
        ('cores: Kalman correct + predict (both axes)', f('kalman_us', '{:.1f} µs'), ''),
        ('cores: controller update (Kalman + Slotine–Li + adaptation)', f('controller_update_us', '{:.1f} µs'),
         'engine python, the reference'),
        ('cores: controller update, engine compiled (the default)',
         f('controller_update_us_compiled', '{:.1f} µs'),
         f'bit-identical; first call (compile or cache load, in the constructor) '
         f'{f("controller_compiled_first_call_s", "{:.2f}")} s'),
        ('cores: adaptive law alone', f('adaptive_law_us', '{:.1f} µs'), ''),
        ('headless closed loop at 1 kHz (numba engine)', f('headless_rtf_1khz', '{:.0f}× real time'),
         f'{target(res, "headless_rtf_1khz")}; {f("headless_us_per_sample_1khz", "{:.2f}")} µs a '
         f'sample; first call (compile or cache) {f("headless_numba_first_call_s", "{:.1f}")} s'),
        ('headless closed loop at 1 kHz (Python reference cores)',
         f('headless_rtf_1khz_python', '{:.0f}× real time'), 'the reference the engine is tested against'),
    ] + _graph_rows(res, f)


def _graph_rows(res: dict, f) -> list[tuple[str, str, str]]:
    """The ping-pongs, the controller's handling, lockstep and the realtime tracking."""
    return [
        ('raw rclpy ping-pong (two processes)', f('pingpong_steps_per_s', '{:.0f} steps/s'),
         f'p50 {f("pingpong_rtt_p50_us", "{:.0f}")} µs, p99 {f("pingpong_rtt_p99_us", "{:.0f}")} µs'),
        ('a reliable writer waiting for its reader\'s acknowledgements (a node\'s teardown), '
         'two processes, p50', f'{f("ack_wait_p50_s_packaged", "{:.3f}")} s / '
         f'{f("ack_wait_p50_s_fastdds_default", "{:.2f}")} s',
         f'the nodes\' transport profile (xytable_common.transport: heartbeat '
         f'{HEARTBEAT_PERIOD_S * 1e3:g} ms) / Fast DDS\'s own defaults (3 s)'),
        ('raw rclpy ping-pong (two nodes in one process)',
         f('pingpong_inprocess_steps_per_s', '{:.0f} steps/s'),
         f'the best way: {res.get("pingpong_inprocess_way", "n/a")} (HotPath '
         f'{f("pingpong_inprocess_steps_per_s_hotpath", "{:.0f}")}, EventsExecutor '
         f'{f("pingpong_inprocess_steps_per_s_events", "{:.0f}")})'),
        ('controller handling a sample, take → setpoint publish, p50 (composed lockstep 1 kHz)',
         f'{f("controller_handling_p50_us_compiled", "{:.0f}")} µs compiled / '
         f'{f("controller_handling_p50_us_python", "{:.0f}")} µs python',
         f'ratio {f("controller_handling_ratio", "{:.2f}")} '
         f'({target(res, "controller_handling_ratio")}); of it the nominal sample\'s kernel '
         f'{f("controller_update_in_node_p50_us_compiled", "{:.0f}")} µs / the update '
         f'{f("controller_update_in_node_p50_us_python", "{:.0f}")} µs'),
        ('lockstep graph 200 Hz (recorder included)', f('lockstep_samples_per_s_200hz', '{:.0f} samples/s'),
         f'RTF {f("lockstep_rtf_200hz", "{:.2f}")}, ratio {f("lockstep_ratio_200hz", "{:.3f}")} '
         f'({target(res, "lockstep_ratio_200hz")})'),
        ('lockstep graph 1 kHz (recorder included)', f('lockstep_samples_per_s_1khz', '{:.0f} samples/s'),
         f'RTF {f("lockstep_rtf_1khz", "{:.2f}")}, ratio {f("lockstep_ratio_1khz", "{:.3f}")} '
         f'({target(res, "lockstep_ratio_1khz")})'),
        ('lockstep composed rig 200 Hz (one process, recorder included)',
         f('lockstep_samples_per_s_200hz_composed', '{:.0f} samples/s'),
         f'RTF {f("lockstep_rtf_200hz_composed", "{:.2f}")} '
         f'({target(res, "lockstep_rtf_200hz_composed")}); whole command '
         f'{f("lockstep_command_rtf_200hz_composed", "{:.2f}")}'),
        ('lockstep composed rig 1 kHz', f('lockstep_samples_per_s_1khz_composed', '{:.0f} samples/s'),
         f'RTF {f("lockstep_rtf_1khz_composed", "{:.2f}")} '
         f'({target(res, "lockstep_rtf_1khz_composed")}); whole command '
         f'{f("lockstep_command_rtf_1khz_composed", "{:.2f}")}; ratio to the in-process '
         f'ping-pong {f("lockstep_inprocess_ratio_1khz_composed", "{:.3f}")} '
         f'({target(res, "lockstep_inprocess_ratio_1khz_composed")}); engine python '
         f'{f("lockstep_samples_per_s_1khz_composed_python", "{:.0f}")} samples/s'),
        ('realtime 200 Hz: tracking ratio (full-adaptive, y max last cycle, realtime / lockstep)',
         f('realtime_tracking_ratio_200hz', '{:.2f}'), target(res, 'realtime_tracking_ratio_200hz')),
        ('realtime 1 kHz: tracking ratio', f('realtime_tracking_ratio_1khz', '{:.2f}'),
         target(res, 'realtime_tracking_ratio_1khz')),
        ('realtime 2 kHz: tracking ratio', f('realtime_tracking_ratio_2khz', '{:.2f}'),
         target(res, 'realtime_tracking_ratio_2khz')),
    ]


def _realtime_rows(res: dict, f) -> list[tuple[str, str, str]]:
    """Late/missing, latency against the counters, lateness, steal, CPU: per rate."""
    rows = [
        (f'wake-up of a SCHED_FIFO thread at 1 kHz {label}, p50 / p99 / p99.9 / max',
         ' / '.join(f(f'wakeup_{q}_{key}', '{:.0f}') for q in ('p50_us', 'p99_us', 'p999_us',
                                                               'max_us')) + ' µs late', note)
        for key, label, note in (
            ('default', 'as the OS idles the CPUs', 'the floor under every wake-up of the loop'
             + ('' if res.get('wakeup_fifo', True) else ' (SCHED_FIFO refused: normal)')),
            ('latency0', 'with --cpu-latency-us 0', 'what the realtime runs hold'
             + ('' if res.get('wakeup_latency_request_held', True) else
                ' (REFUSED here: the default idling)')))]
    for key, label in (('200hz', '200 Hz'), ('1khz', '1 kHz'), ('2khz', '2 kHz')):
        cpu = res.get(f'realtime_cpu_percent_{key}') or {}
        rows += [
            (f'realtime {label}: late / missing setpoints',
             f'{percent(res, f"realtime_late_fraction_{key}")} / '
             f'{percent(res, f"realtime_missing_fraction_{key}")}',
             (f'{target(res, "realtime_late_fraction_1khz")}; '
              f'{target(res, "realtime_late_missing_fraction_1khz")}') if key == '1khz' else ''),
            (f'realtime {label}: t_k → setpoint k+1 arrival, p50 / p99',
             f'{f(f"realtime_latency_p50_ms_{key}", "{:.3f}")} / '
             f'{f(f"realtime_latency_p99_ms_{key}", "{:.3f}")} ms',
             f'not on time {res.get(f"realtime_not_on_time_{key}")} = after their instant '
             f'{res.get(f"realtime_latency_over_period_{key}")} + never sent '
             f'{res.get(f"realtime_unanswered_{key}")} (mismatch '
             f'{res.get(f"realtime_counter_mismatch_{key}")})'),
            (f'realtime {label}: sampling lateness p99 / max, overruns',
             f'{f(f"realtime_lateness_p99_us_{key}", "{:.0f}")} / '
             f'{f(f"realtime_lateness_max_us_{key}", "{:.0f}")} µs, '
             f'{res.get(f"realtime_overruns_{key}")}', ''),
            (f'realtime {label}: CPU taken by the hypervisor during the run (steal)',
             percent(res, f'realtime_steal_fraction_{key}', 1),
             'a VM: stolen time stalls the sample loop, whatever its priority'),
            (f'realtime {label}: CPU per node while the hardware sampled (% of a core)',
             ', '.join(f'{k} {v:.0f} %' for k, v in cpu.items()) or 'n/a',
             f'controller: {target(res, "realtime_controller_cpu_percent_1khz")}'
             if key == '1khz' else ''),
        ]
    return rows


def _bag_rows(res: dict, f) -> list[tuple[str, str, str]]:
    """The recorder and the analysis."""
    return [
        ('recorder at 1 kHz realtime', f('recorder_messages_per_s_1khz', '{:.0f} msg/s'),
         f'published encoder samples missing from the bag: {res.get("recorder_lost_samples_1khz")}'),
        ('recorder in lockstep 1 kHz (flow-controlled)', f('lockstep_messages_per_s_1khz', '{:.0f} msg/s'),
         f'encoder samples missing from the bag: {res.get("lockstep_lost_samples_1khz")}'),
        ('analyze a 1 kHz bag', f('analyze_s_60s_1khz', '{:.2f} s'),
         f'{f("analyze_bag_duration_s", "{:.0f}")} s bag scaled to 60 s; '
         f'{target(res, "analyze_s_60s_1khz")}'),
    ]


def runs_lines(runs: list[dict]) -> list[str]:
    """Every graph run that failed or faulted, with why and where its time went."""
    bad = [r for r in runs if r['status'] != 'ok']
    if not runs:
        return []
    if not bad:
        return [f'All {len(runs)} graph runs of this invocation completed without a fault.']
    return [f'{len(bad)} of {len(runs)} graph runs did not complete cleanly (their figures are '
            'n/a above):', ''] + [f'- `{r["name"]}` {r["status"]}: {failed_line(r)}' for r in bad]


def benchmarks_document(res: dict) -> str:
    """BENCHMARKS.md from one ``./xytable bench`` invocation's results."""
    g = formatter(res)
    parts = [
        '# Benchmarks', '',
        f'Generated by `./xytable bench --document BENCHMARKS.md` from one invocation '
        f'(`{res.get("command")}`, commit `{res.get("commit")}`): every number, verdict and '
        'claim below is computed from its results (`--json` prints them; `--results-json FILE` '
        'regenerates this page from saved ones). Two cores are shared by every process and the '
        'DDS threads: expect ±30 % between invocations. Targets are reported here, never '
        'asserted in tests. The realtime study over scenarios, seeds, 1 kHz and the driver '
        'path is a document of its own: [docs/realtime_study.md](docs/realtime_study.md).', '',
        markdown(res), '', *runs_lines(res.get('runs', [])), '',
        '## Realtime', '', realtime_prose(res), '',
        '## What bounds the figures', '',
        '**The sample path (HotPath).** rclpy\'s executors rebuild their wait set from every '
        'entity of a node for each callback they run. The emulator, the controller and the '
        'driver therefore wait on their sample-path subscriptions directly (rclpy\'s WaitSet) '
        'and let the SingleThreadedExecutor serve only the rest (parameters, services, '
        'diagnostics timers) between samples (`xytable_common/hot_path.py`). The sample path\'s '
        'messages are taken and packed as CDR with `struct` (each layout tested against rclpy\'s '
        f'serialisation). At 1 kHz in realtime the controller used '
        f'{(res.get("realtime_cpu_percent_1khz") or {}).get("controller", float("nan")):.0f} % '
        f'and the emulator '
        f'{(res.get("realtime_cpu_percent_1khz") or {}).get(HARDWARE_LABEL, float("nan")):.0f} % '
        'of a core while the hardware sampled (start-up, compilation, teardown excluded).', '',
        f'**Lockstep.** The four-process graph ran {g("lockstep_samples_per_s_200hz", "{:.0f}")} '
        f'samples/s at 200 Hz, {g("lockstep_ratio_200hz", "{:.3f}")} of the raw two-process '
        f'ping-pong ({g("pingpong_steps_per_s", "{:.0f}")} steps/s): each sample is one round '
        f'trip between two processes. Composed in one process (`--compose`) it ran '
        f'{g("lockstep_samples_per_s_200hz_composed", "{:.0f}")} samples/s at 200 Hz and '
        f'{g("lockstep_samples_per_s_1khz_composed", "{:.0f}")} at 1 kHz; each message still goes '
        'through DDS (an outside `ros2 topic echo` sees everything), but no sample waits for '
        'another process to be scheduled. The whole command, start-up and the printed analysis '
        f'included, ran at RTF {g("lockstep_command_rtf_200hz_composed", "{:.1f}")} composed at '
        '200 Hz.', '',
        f'**Headless closed loop.** The compiled engine (`headless_jit.py`, numba) cost '
        f'{g("headless_us_per_sample_1khz", "{:.2f}")} µs a sample '
        f'({g("headless_rtf_1khz", "{:.0f}")}× real time at 1 kHz, {target(res, "headless_rtf_1khz")}); '
        f'the pure-Python reference cores it is tested against bit for bit ran at '
        f'{g("headless_rtf_1khz_python", "{:.0f}")}× (plant step {g("plant_step_us", "{:.1f}")} µs, '
        f'controller update {g("controller_update_us", "{:.1f}")} µs). The first call compiled or '
        f'loaded the cache in {g("headless_numba_first_call_s", "{:.1f}")} s.', '',
        engine_prose(res), '',
        f'**Analysis.** {g("analyze_s_60s_1khz", "{:.2f}")} s per 60 s of a 1 kHz bag, scaled from '
        f'a {g("analyze_bag_duration_s", "{:.0f}")} s bag ({target(res, "analyze_s_60s_1khz")}): '
        'fixed-layout topics are decoded in one vectorised numpy pass '
        '(`xytable_analysis/fast_decode.py`).', '',
        recorder_sentence(res), '']
    return '\n'.join(parts)
