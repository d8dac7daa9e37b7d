"""BENCHMARKS.md's realtime study table and its failed-run lines (pure formatting of the
study's results: xytable_bringup.bench.study_report)."""
from xytable_bringup.bench.report import benchmarks_document
from xytable_bringup.bench.study_report import study_document, study_markdown
from xytable_bringup.bench.verdicts import failed_line, json_safe, verdict


def _row(seed, ratio, timing, **extra):
    return dict(scenario='full-adaptive', rate_hz=200.0, hardware='emulator', seed=seed,
                ratio=ratio, late_fraction=0.001, missing_fraction=0.002, latency_p99_ms=0.5,
                timing=timing, **extra)


def test_the_study_table_shows_the_worst_watchdog_peak_and_sample_gap_over_seeds():
    rows = [_row(1, 1.0, {'setpoint_silence_max': 1.0, 'sample_gap_max_us': 6200.0}),
            _row(2, 1.02, {'setpoint_silence_max': 4.0, 'sample_gap_max_us': 21500.0}),
            _row(3, 0.99, {})]
    table = study_markdown({'machine': 'm', 'date': 'd', 'rows': rows}).splitlines()
    header, rule, line = table[2], table[3], table[4]
    assert header.count('|') == rule.count('|') == line.count('|')
    assert '| 4 (20 ms) / 21.5 ms |' in line


def test_a_failed_run_says_why_where_its_time_went_and_where_its_bag_is():
    r = _row(2, float('inf'), {'setpoint_silence_max': 11.0, 'setpoint_silence_max_at': 812.0,
                               'sample_gap_max_us': 3100.0, 'sample_gap_max_at': 800.0,
                               'take_delay_max_us': 58000.0, 'take_delay_max_at': 801.0},
             error='bench run x failed\n[xytable] the hardware tripped during the run',
             kept_bag='runs/bench-failed/20261217-220000_rt_x')
    line = failed_line(r)
    assert line.startswith('[xytable] the hardware tripped during the run')
    assert 'watchdog peak 11 samples at instant 812' in line
    assert 'longest wait of one in its process 58.0 ms (at sample 801)' in line
    assert line.endswith('(20261217-220000_rt_x)')


def test_the_study_says_the_hosts_wake_up_floor_at_its_start_and_end():
    floor = [{'p50_us': 21.0, 'p99_us': 64.4, 'max_us': 900.0},
             {'p50_us': 35.0, 'p99_us': 910.5, 'max_us': 3283.6}]
    text = study_document({'machine': 'm', 'date': 'd', 'rows': [_row(1, 1.0, {})],
                           'wakeup_floor': floor})
    assert 'p50 21 / p99 64 / max 900 µs; p50 35 / p99 910 / max 3284 µs.' in text


def test_every_target_has_a_verdict_and_a_failed_run_is_named():
    assert verdict(2.45, '>=', 3.0) == 'not met' and verdict(3.1, '>=', 3.0) == 'met'
    assert verdict(None, '<', 2.0) == 'not measured'
    res = {'command': './xytable bench', 'commit': 'abc123', 'lockstep_rtf_1khz_composed': 2.45,
           'analyze_s_60s_1khz': 2.06, 'realtime_tracking_ratio_200hz': 1.0,
           'runs': [{'name': 'rt_full-adaptive_1000hz_s1_emulator', 'status': 'failed',
                     'why': '[xytable] tripped during the run: hardware: no valid setpoint for '
                            '51 samples (timeout 50)', 'kept_bag': None, 'timing': {}},
                    {'name': 'lockstep_200hz', 'status': 'ok', 'why': ''}]}
    doc = benchmarks_document(res)
    assert 'commit `abc123`' in doc
    assert 'RTF 2.45 (target RTF ≥ 3: not met)' in doc
    assert '2.06 s | 17' not in doc and 'target < 2 s for 60 s: not met' in doc
    assert 'target ≤ 1.25: met' in doc
    assert '1 of 2 graph runs did not complete cleanly' in doc
    assert '`rt_full-adaptive_1000hz_s1_emulator` failed: [xytable] tripped during the run' in doc
    # claims that need a measurement are not made without one
    assert "encoder stream is the lockstep run's" not in doc
    assert 'No published message is lost' not in doc and 'none is missing' not in doc


def test_the_study_says_met_or_not_met_per_case_and_names_a_failed_pair():
    rows = [_row(1, 1.0, {}), _row(2, None, {}, error='rt_x failed: [xytable] tripped'),
            dict(_row(1, 1.3, {}), scenario='pd')]
    doc = study_document({'machine': 'm', 'date': 'd', 'command': 'c', 'commit': 'abc',
                          'rows': rows})
    assert '| full-adaptive, 200 Hz, emulator | 1.00, failed | n/a | ≤ 1.25: not measured' in doc
    assert '| pd, 200 Hz, emulator | 1.30 | 1.30 | ≤ 1.1: not met |' in doc
    assert '0 of 2 cases meet their target. 1 run pair(s) did not complete:' in doc


def test_results_json_is_strict_and_an_unmeasured_latency_reads_n_a():
    import json
    study = {'machine': 'm', 'date': 'd', 'command': 'c', 'commit': 'abc', 'cycles': 4,
             'rows': [{'scenario': 'full-adaptive', 'rate_hz': 200.0, 'hardware': 'driver',
                       'seed': s, 'ratio': 1.0, 'encoder_stream': None, 'late_fraction': 0.0,
                       'missing_fraction': 0.0, 'latency_p99_ms': float('nan'),
                       'steal_fraction': 0.0, 'timing': {}} for s in (1, 2)]}
    safe = json_safe(study)
    text = json.dumps(safe, allow_nan=False)
    assert 'NaN' not in text and safe['rows'][0]['latency_p99_ms'] is None
    for s in (study, json.loads(text)):
        row = study_markdown(s).splitlines()[-1]
        assert '| n/a |' in row and 'nan' not in row


def test_the_composed_ratios_are_the_median_rounds_with_their_own_figures(monkeypatch):
    """bench/composed.py: each ratio is its rounds' median, and the figures reported beside
    it come from that round (ratio = figure / figure)."""
    from xytable_bringup.bench import composed
    from xytable_bringup.bench.runs import RunLog
    pingpongs = iter([10000.0, 8000.0, 12000.0])
    rates = iter([5000.0, 4800.0, 6600.0])          # rounds' ratios 0.50, 0.60, 0.55
    handling = iter([(18.0, 60.0), (20.0, 50.0), (16.0, 64.0)])   # 0.30, 0.40, 0.25

    def graph_run(env, out, name, rate, cycles, mode, compose, sets=()):
        assert compose and rate == 1000.0 and mode == 'lockstep'
        if sets:
            _c, py = current[0]
            return dict(_fig, samples_per_s=2000.0, handling_p50_us=py, update_p50_us=19.0)
        current[0] = next(handling)
        return dict(_fig, samples_per_s=next(rates), handling_p50_us=current[0][0],
                    update_p50_us=4.0)
    current = [None]
    _fig = {'rtf': 5.0, 'messages_per_s': 1.0, 'lost_encoder_samples': 0, 'cpu_percent': {},
            'samples': 1000, 'command_s': 1.0}
    monkeypatch.setattr(composed, 'graph_run', graph_run)
    monkeypatch.setattr(composed, 'pingpong_inprocess', lambda env, n: {
        'pingpong_inprocess_steps_per_s': next(pingpongs), 'pingpong_inprocess_way': 'hotpath'})
    res = {}
    composed.composed_rounds(res, {}, '/tmp', 2000.0, False, lambda _m: None, RunLog())
    assert [round(r['ratio'], 2) for r in res['composed_rounds']] == [0.5, 0.6, 0.55]
    assert res['lockstep_inprocess_ratio_1khz_composed'] == 6600.0 / 12000.0
    assert res['pingpong_inprocess_steps_per_s'] == 12000.0
    assert res['lockstep_samples_per_s_1khz_composed'] == 6600.0
    assert res['controller_handling_ratio'] == 0.3
    assert (res['controller_handling_p50_us_compiled'],
            res['controller_handling_p50_us_python']) == (18.0, 60.0)
