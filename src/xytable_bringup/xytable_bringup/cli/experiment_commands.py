"""The commands of the experiments and the benchmarks: reproduce, bench, sweep, dask, study."""
from __future__ import annotations

import os
import sys

from xytable_contract.params import sample_rate_refusal
from xytable_bringup.graph.run import repo_root


def cmd_reproduce(args) -> int:
    """./xytable reproduce [--plant rig]"""
    from xytable_bringup.experiments.reproduce import reproduce
    if args.plant not in ('appendix', 'rig'):
        print(f'[xytable] reproduce: --plant {args.plant!r}: appendix (the simulation cases) | '
              'rig (the experiments)', file=sys.stderr)
        return 2
    out = args.out or os.path.join(repo_root(), 'runs', 'reproduction' if args.plant == 'appendix'
                                   else 'experiments')
    bags = os.path.join(out, 'bags')
    if os.path.exists(bags):
        if not args.overwrite:
            print(f'[xytable] reproduce: {out} holds bags of an earlier reproduction; choose '
                  'another --out or pass --overwrite', file=sys.stderr)
            return 2
        import shutil
        shutil.rmtree(bags)
    refusal = sample_rate_refusal(args.sample_rate) or (
        f'--seeds {args.seeds}: allowed 1 or more' if args.seeds < 1 else None)
    if refusal:
        print(f'[xytable] reproduce: {refusal}', file=sys.stderr)
        return 2
    try:
        if args.plant == 'rig':
            from xytable_bringup.experiments.rig import experiments
            experiments(out, seeds=args.seeds, rate=args.sample_rate, jobs=args.jobs)
            return 0
        reproduce(out, seeds=args.seeds, rate=args.sample_rate, quick=args.quick, jobs=args.jobs,
                  compose=not args.processes)
    except RuntimeError as exc:
        print(f'[xytable] reproduce: {exc}', file=sys.stderr)
        return 3
    return 0


def cmd_bench(args) -> int:
    """./xytable bench [--realtime-study]: measure (or load --results-json), write the document
    (--document), print the JSON (--json) or the table. Every run is in the results with its
    status; the exit code is 3 if any run failed or faulted, after everything is written."""
    import json
    from xytable_bringup.bench import report as bench_report, study_report
    from xytable_bringup.bench.verdicts import json_safe
    log = (lambda *a: print(*a, file=sys.stderr, flush=True))
    if args.results_json:
        try:
            with open(args.results_json, encoding='utf-8') as fh:
                res = json.load(fh)
        except (OSError, ValueError) as exc:
            print(f'[xytable] bench: --results-json {args.results_json}: {exc}', file=sys.stderr)
            return 2
        study = 'rows' in res
    else:
        from xytable_bringup.bench.suite import bench, realtime_study
        study = args.realtime_study
        res = (realtime_study(seeds=tuple(range(1, args.seeds + 1)), log=log) if study
               else bench(quick=args.quick, log=log))
    if args.document:
        with open(args.document, 'w', encoding='utf-8') as fh:
            fh.write(study_report.study_document(res) if study
                     else bench_report.benchmarks_document(res))
        print(f'[xytable] bench: wrote {args.document}', file=sys.stderr)
    if args.json:
        print(json.dumps(json_safe(res), indent=2, allow_nan=False))
    else:
        print(study_report.study_markdown(res) if study else bench_report.markdown(res))
    bad = [r for r in res.get('runs', []) if r['status'] != 'ok']
    for r in bad:
        print(f'[xytable] bench: run {r["name"]} {r["status"]}: {r["why"]}', file=sys.stderr)
    return 3 if bad else 0


def cmd_sweep(args) -> int:
    """./xytable sweep"""
    from xytable_bringup.experiments.sweep import sweep
    from xytable_bringup.experiments.sweep_spec import SpecError
    name = os.path.splitext(os.path.basename(args.spec))[0]
    out = args.out or os.path.join(repo_root(), 'runs', 'sweeps', name + ('_quick' if args.quick else ''))
    try:
        sweep(args.spec, out, workers=args.workers, scheduler=args.scheduler, quick=args.quick,
              progress=not args.no_progress)
    except SpecError as exc:
        print(f'[xytable] {exc}', file=sys.stderr)
        return 2
    except OSError as exc:      # e.g. a scheduler that cannot be reached
        print(f'[xytable] sweep: {exc}; is the scheduler at {args.scheduler} running '
              '(dask scheduler)?', file=sys.stderr)
        return 3
    return 0


def cmd_dask(args) -> int:
    """./xytable dask scheduler|worker: dask's own command in this workspace's environment.

    A scheduler unpickles the sweep's tasks and a worker runs them: both import
    xytable_bringup, which a `dask scheduler` started outside the workspace cannot. One worker
    process a core, one thread each (the points are single-threaded), unless told otherwise."""
    from xytable_bringup.experiments.cluster import dask_command
    try:
        cmd = dask_command(args.role, args.address, list(args.dask_args))
    except ValueError as exc:
        print(f'[xytable] dask: {exc}', file=sys.stderr)
        return 2
    sys.stdout.flush()
    os.execv(sys.executable, cmd)
    return 0    # not reached


def cmd_study(args) -> int:
    """./xytable study"""
    from xytable_bringup.experiments.study import study
    from xytable_bringup.experiments.sweep_spec import SpecError
    out = args.out or os.path.join(repo_root(), 'docs', 'adaptation')
    try:
        written = study(repo_root(), out, workers=args.workers, seeds=args.seeds,
                        log=lambda m: print(m, file=sys.stderr, flush=True))
    except (SpecError, OSError) as exc:
        print(f'[xytable] study: {exc}', file=sys.stderr)
        return 3
    for path in written:
        print(f'wrote {path}')
    return 0
