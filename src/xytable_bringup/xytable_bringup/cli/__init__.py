"""The xytable project command (``./xytable``): dispatches subcommands.

Run ``./xytable --help`` for the list; each subcommand has its own ``--help``.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys

from xytable_contract.params import sample_rate_refusal


def _root() -> str:
    return os.environ.get('XYTABLE_ROOT', os.getcwd())


def cmd_run(args) -> int:
    """./xytable run"""
    from xytable_bringup.graph.run import prepare, RunError, RunSpec
    from xytable_bringup.graph.results import print_result
    from xytable_bringup.graph.supervisor import execute
    from xytable_bringup.graph.scenarios import load_scenarios
    from xytable_bringup.cli.args import parse_inject
    if args.list:
        for name, (desc, _) in load_scenarios().items():
            print(f'{name:<24} {desc}')
        return 0
    try:
        inject = parse_inject(args.inject)
    except ValueError as exc:
        print(f'[xytable] {exc}', file=sys.stderr)
        return 2
    spec = RunSpec(scenario=args.scenario, cycles=args.cycles, clock_mode=args.mode,
                   sample_rate_hz=args.sample_rate, seed=args.seed, bag=args.bag,
                   sets=args.set or [], domain_id=args.domain_id, ripple=not args.no_ripple,
                   inject=inject, hardware=args.hardware, port=args.port,
                   board_args=(args.board_args or '').split(),
                   stall_timeout_s=args.stall_timeout, rt_priority=args.rt_priority,
                   cpu_latency_us=args.cpu_latency_us, compose=args.compose, nominal=args.nominal,
                   plant=args.plant, live_port=args.live)
    try:
        prep = prepare(spec)
    except RunError as exc:
        print(f'[xytable] {exc}', file=sys.stderr)
        return exc.code
    code = execute(prep)
    if os.path.isdir(prep.bag) and os.path.exists(os.path.join(prep.bag, 'metadata.yaml')):
        try:
            fault = print_result(prep)
        except Exception as exc:  # noqa: BLE001 - report, keep the exit code of the run
            print(f'[xytable] could not analyse {prep.bag}: {exc}', file=sys.stderr)
            code = code or 3
        else:
            if fault and code == 0:
                print(f'[xytable] tripped during the run: {fault}. Zero current from then '
                      'on; the faulted cycles are not evaluated', file=sys.stderr)
                code = 3
    elif os.path.isdir(prep.bag):
        print(f'[xytable] bag {prep.bag} was not closed; repair it with ./xytable repair {prep.bag}',
              file=sys.stderr)
    return code


def cmd_frf(args) -> int:
    """./xytable frf"""
    from xytable_analysis.bag_io import BagError
    from xytable_bringup.experiments.frf import frf
    from xytable_bringup.graph.run import RunError, RunSpec
    spec = RunSpec(scenario='frf', clock_mode=args.mode, sample_rate_hz=args.sample_rate,
                   seed=args.seed, bag=args.bag, sets=args.set or [], domain_id=args.domain_id,
                   ripple=not args.no_ripple, hardware=args.hardware, port=args.port,
                   rt_priority=args.rt_priority, cpu_latency_us=args.cpu_latency_us,
                   experiment='frf', plant=args.plant)
    command = './xytable ' + ' '.join(sys.argv[1:]) if sys.argv[1:2] == ['frf'] else './xytable frf'
    try:
        return frf(spec, args.axis, args.out, command)
    except RunError as exc:
        print(f'[xytable] {exc}', file=sys.stderr)
        return exc.code
    except (BagError, ValueError) as exc:
        print(f'[xytable] frf: {exc}', file=sys.stderr)
        return 3


def cmd_identify(args) -> int:
    """./xytable identify"""
    from xytable_analysis.bag_io import BagError
    from xytable_bringup.experiments.identify import identify
    from xytable_bringup.graph.run import RunError, RunSpec
    spec = RunSpec(scenario='identify', clock_mode=args.mode, sample_rate_hz=args.sample_rate,
                   seed=args.seed, bag=args.bag, sets=args.set or [], domain_id=args.domain_id,
                   ripple=not args.no_ripple, hardware=args.hardware, port=args.port,
                   rt_priority=args.rt_priority, cpu_latency_us=args.cpu_latency_us,
                   experiment='identify', plant=args.plant)
    try:
        return identify(spec, args.axis, args.out)
    except RunError as exc:
        print(f'[xytable] {exc}', file=sys.stderr)
        return exc.code
    except BagError as exc:
        print(f'[xytable] identify: {exc}', file=sys.stderr)
        return 3


def cmd_analyze(args) -> int:
    """./xytable analyze"""
    from xytable_analysis.bag_io import BagError
    from xytable_analysis.report import analyze
    try:
        print(analyze(args.bags, as_json=args.json, plot_dir=args.plot, cycle=args.cycle))
    except (BagError, ValueError) as exc:
        print(f'[xytable] analyze: {exc}', file=sys.stderr)
        return 2
    return 0


def cmd_repair(args) -> int:
    """./xytable repair"""
    from xytable_bag.repair import repair, RepairError
    try:
        report = repair(args.bag)
    except RepairError as exc:
        print(f'[xytable] repair: {exc}', file=sys.stderr)
        return 2
    print(report)
    return 0


def cmd_replay(args) -> int:
    """./xytable replay"""
    exe_args = ['--ros-args', '-p', f'bag_path:={os.path.abspath(args.bag)}',
                '-p', f'rate:={args.rate}', '-p', f'loop:={"true" if args.loop else "false"}']
    if args.wait_for_subscribers:
        exe_args += ['-p', f'wait_for_subscribers:={args.wait_for_subscribers}',
                     '-p', 'wait_for_subscribers_s:=30.0']
    if args.topics:
        exe_args += ['-p', 'topics:=[' + ','.join(f'"{t}"' for t in args.topics) + ']']
    from xytable_bringup.graph.nodes import executable
    try:
        exe = executable('xytable_bag', 'replay_node')
    except FileNotFoundError as exc:
        print(f'[xytable] {exc}', file=sys.stderr)
        return 2
    return subprocess.call([exe, *exe_args])


def cmd_reproduce(args) -> int:
    """./xytable reproduce [--plant rig]"""
    from xytable_bringup.experiments.reproduce import reproduce
    if args.plant not in ('appendix', 'rig'):
        print(f'[xytable] reproduce: --plant {args.plant!r}: appendix (the simulation cases) | '
              'rig (the experiments)', file=sys.stderr)
        return 2
    out = args.out or os.path.join(_root(), 'runs', 'reproduction' if args.plant == 'appendix'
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


def cmd_test(args) -> int:
    """./xytable test"""
    root = _root()
    paths = [os.path.join('src', p, 'test') for p in sorted(os.listdir(os.path.join(root, 'src')))
             if os.path.isdir(os.path.join(root, 'src', p, 'test'))] + ['tests']
    if any(not a.startswith('-') for a in args.pytest_args):
        paths = []    # the user named what to run
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    cmd = [sys.executable, '-m', 'pytest', '-p', 'no:cacheprovider', *paths, *args.pytest_args]
    return subprocess.call(cmd, cwd=root, env=env)


def cmd_sweep(args) -> int:
    """./xytable sweep"""
    from xytable_bringup.experiments.sweep import SpecError, sweep
    name = os.path.splitext(os.path.basename(args.spec))[0]
    out = args.out or os.path.join(_root(), 'runs', 'sweeps', name + ('_quick' if args.quick else ''))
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
    from xytable_bringup.experiments.sweep import SpecError
    out = args.out or os.path.join(_root(), 'docs', 'adaptation')
    try:
        written = study(_root(), out, workers=args.workers, seeds=args.seeds,
                        log=lambda m: print(m, file=sys.stderr, flush=True))
    except (SpecError, OSError) as exc:
        print(f'[xytable] study: {exc}', file=sys.stderr)
        return 3
    for path in written:
        print(f'wrote {path}')
    return 0


def cmd_lock(args) -> int:
    """./xytable lock: regenerate requirements-lock.txt from the venv (INSTALLER == pip)."""
    import importlib.metadata as md
    lines = sorted({f"{d.metadata['Name']}=={d.version}" for d in md.distributions()
                    if (d.read_text('INSTALLER') or '').strip() == 'pip'
                    and d.metadata['Name'].lower() not in ('pip', 'setuptools', 'wheel')},
                   key=str.lower)
    path = os.path.join(_root(), 'requirements-lock.txt')
    with open(path, 'w', encoding='utf-8') as fh:
        fh.write('# Full lock of the xytable venv (generated by ./xytable lock from the dists pip '
                 'installed;\n# pip freeze is wrong for the ros-* wheels). Install with: pip '
                 'install -r requirements-lock.txt\n')
        fh.write('\n'.join(lines) + '\n')
    print(f'wrote {len(lines)} pins to {path}')
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ./xytable."""
    from xytable_bringup.cli import args as cli_args
    p = argparse.ArgumentParser(
        prog='./xytable',
        description='xytable: an emulated XY-table rig (de Jager, adaptive extended friction '
                    'compensation) as a ROS 2 Jazzy node graph. The first call bootstraps the '
                    'workspace (venv, locked wheels, colcon build).')
    sub = p.add_subparsers(dest='command', metavar='COMMAND')
    cmd = {name[4:]: f for name, f in globals().items() if name.startswith('cmd_')}
    for add in (cli_args.add_run, cli_args.add_identify, cli_args.add_frf, cli_args.add_data,
                cli_args.add_experiments, cli_args.add_cluster, cli_args.add_tools):
        add(sub, cmd)
    return p


def main(argv=None) -> int:
    """Entry point of ./xytable."""
    import faulthandler
    import signal
    # `kill -USR1 <pid>` prints every thread's stack to stderr: where a command that does
    # not end is waiting
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra:
        if getattr(args, 'func', None) is not cmd_test:
            parser.error(f'unrecognized arguments: {" ".join(extra)}')
        args.pytest_args = list(args.pytest_args) + extra   # ./xytable test -q -k name
    if not getattr(args, 'func', None):
        parser.print_help()
        return 0
    return int(args.func(args))


if __name__ == '__main__':
    sys.exit(main())
