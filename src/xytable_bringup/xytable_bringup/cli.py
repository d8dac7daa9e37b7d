"""The xytable project command (``./xytable``): dispatches subcommands.

Run ``./xytable --help`` for the list; each subcommand has its own ``--help``.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys

from xytable_contract.codes import DEFAULT_SAMPLE_RATE_HZ, SAMPLE_RATE_MAX_HZ, SAMPLE_RATE_MIN_HZ

RATE_HELP = f'sample rate [Hz], {SAMPLE_RATE_MIN_HZ:g}..{SAMPLE_RATE_MAX_HZ:g}'


def _root() -> str:
    return os.environ.get('XYTABLE_ROOT', os.getcwd())


def cmd_run(args) -> int:
    """./xytable run"""
    from xytable_bringup.run import prepare, RunError, RunSpec
    from xytable_bringup.results import print_result
    from xytable_bringup.supervisor import execute
    from xytable_bringup.scenarios import load_scenarios
    if args.list:
        for name, (desc, _) in load_scenarios().items():
            print(f'{name:<24} {desc}')
        return 0
    try:
        inject = _parse_inject(args.inject)
    except ValueError as exc:
        print(f'[xytable] {exc}', file=sys.stderr)
        return 2
    spec = RunSpec(scenario=args.scenario, cycles=args.cycles, clock_mode=args.mode,
                   sample_rate_hz=args.sample_rate, seed=args.seed, bag=args.bag,
                   sets=args.set or [], domain_id=args.domain_id, ripple=not args.no_ripple,
                   inject=inject, hardware=args.hardware, port=args.port,
                   board_args=(args.board_args or '').split(),
                   stall_timeout_s=args.stall_timeout, rt_priority=args.rt_priority,
                   compose=args.compose, nominal=args.nominal)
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


def cmd_identify(args) -> int:
    """./xytable identify"""
    from xytable_analysis.bag_io import BagError
    from xytable_bringup.identify import identify
    from xytable_bringup.run import RunError, RunSpec
    spec = RunSpec(scenario='identify', clock_mode=args.mode, sample_rate_hz=args.sample_rate,
                   seed=args.seed, bag=args.bag, sets=args.set or [], domain_id=args.domain_id,
                   ripple=not args.no_ripple, hardware=args.hardware, port=args.port,
                   rt_priority=args.rt_priority, experiment='identify')
    try:
        return identify(spec, args.axis, args.out)
    except RunError as exc:
        print(f'[xytable] {exc}', file=sys.stderr)
        return exc.code
    except BagError as exc:
        print(f'[xytable] identify: {exc}', file=sys.stderr)
        return 3


def _parse_inject(text: str | None) -> dict:
    if not text:
        return {}
    names = {'delay': 'delay_s', 'jitter': 'jitter_s', 'drop': 'drop_probability', 'seed': 'seed'}
    out = {}
    for item in text.split(','):
        key, _, value = item.partition('=')
        if key not in names:
            raise ValueError(f'--inject {text!r}: unknown key {key!r}; use delay=S,jitter=S,drop=P,seed=N')
        try:
            out[names[key]] = int(value) if key == 'seed' else float(value)
        except ValueError:
            raise ValueError(f'--inject {text!r}: {key} needs a number') from None
    return out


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
    from xytable_bringup.graph import executable
    try:
        exe = executable('xytable_bag', 'replay_node')
    except FileNotFoundError as exc:
        print(f'[xytable] {exc}', file=sys.stderr)
        return 2
    return subprocess.call([exe, *exe_args])


def cmd_reproduce(args) -> int:
    """./xytable reproduce"""
    from xytable_bringup.reproduce import reproduce
    out = args.out or os.path.join(_root(), 'runs', 'reproduction')
    bags = os.path.join(out, 'bags')
    if os.path.exists(bags):
        if not args.overwrite:
            print(f'[xytable] reproduce: {out} holds bags of an earlier reproduction; choose '
                  'another --out or pass --overwrite', file=sys.stderr)
            return 2
        import shutil
        shutil.rmtree(bags)
    if not SAMPLE_RATE_MIN_HZ <= args.sample_rate <= SAMPLE_RATE_MAX_HZ or args.seeds < 1:
        print(f'[xytable] reproduce: --sample-rate must be in {SAMPLE_RATE_MIN_HZ:g} .. '
              f'{SAMPLE_RATE_MAX_HZ:g} Hz and --seeds >= 1',
              file=sys.stderr)
        return 2
    try:
        reproduce(out, seeds=args.seeds, rate=args.sample_rate, quick=args.quick, jobs=args.jobs,
                  compose=not args.processes)
    except RuntimeError as exc:
        print(f'[xytable] reproduce: {exc}', file=sys.stderr)
        return 3
    return 0


def cmd_bench(args) -> int:
    """./xytable bench"""
    from xytable_bringup.bench import bench, markdown, realtime_study, study_markdown
    log = (lambda *a: print(*a, file=sys.stderr, flush=True))
    try:
        if args.realtime_study:
            res = realtime_study(seeds=tuple(range(1, args.seeds + 1)), log=log)
            import json
            print(json.dumps(res, indent=2) if args.json else study_markdown(res))
            return 0
        import json
        if args.results_json:
            with open(args.results_json, encoding='utf-8') as fh:
                res = json.load(fh)
        else:
            res = bench(quick=args.quick, log=log)
    except RuntimeError as exc:
        print(f'[xytable] bench: {exc}', file=sys.stderr)
        return 3
    except (OSError, ValueError) as exc:
        print(f'[xytable] bench: --results-json {args.results_json}: {exc}', file=sys.stderr)
        return 2
    if args.document:
        from xytable_bringup.bench import benchmarks_document
        study = None
        if args.study_json:
            try:
                with open(args.study_json, encoding='utf-8') as fh:
                    study = json.load(fh)
            except (OSError, ValueError) as exc:
                print(f'[xytable] bench: --study-json {args.study_json}: {exc}', file=sys.stderr)
                return 2
        with open(args.document, 'w', encoding='utf-8') as fh:
            fh.write(benchmarks_document(res, study))
        print(f'[xytable] bench: wrote {args.document}', file=sys.stderr)
    if args.json:
        print(json.dumps(res, indent=2))
    else:
        print(markdown(res))
    return 0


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
    from xytable_bringup.sweep import SpecError, sweep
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


def cmd_study(args) -> int:
    """./xytable study"""
    from xytable_bringup.study import study
    from xytable_bringup.sweep import SpecError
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
    from xytable_bringup.scenarios import default_scenario
    p = argparse.ArgumentParser(
        prog='./xytable',
        description='xytable: an emulated XY-table rig (de Jager, adaptive extended friction '
                    'compensation) as a ROS 2 Jazzy node graph. The first call bootstraps the '
                    'workspace (venv, locked wheels, colcon build).')
    sub = p.add_subparsers(dest='command', metavar='COMMAND')

    r = sub.add_parser('run', help='run one experiment through the node graph and record a bag')
    r.add_argument('--scenario', default=default_scenario(),
                   help='paper case: a file of src/xytable_bringup/scenarios/ (see --list)')
    r.add_argument('--list', action='store_true', help='list the scenarios and exit')
    r.add_argument('--cycles', type=int, default=4, help='number of 3.5 s cycles (default 4)')
    r.add_argument('--mode', default='lockstep', choices=('lockstep', 'realtime'),
                   help='sample clock: lockstep (deterministic, fast) or realtime (wall clock)')
    r.add_argument('--sample-rate', type=float, default=DEFAULT_SAMPLE_RATE_HZ, help=RATE_HELP)
    r.add_argument('--seed', type=int, default=1, help='torque-ripple seed')
    r.add_argument('--bag', help='bag directory to create (default runs/<time>_<scenario>_s<seed>)')
    r.add_argument('--set', action='append', metavar='NODE.PARAM=VALUE',
                   help='override a node parameter (hw_sim, controller, trajectory, recorder)')
    r.add_argument('--domain-id', type=int, help='ROS_DOMAIN_ID for the run (default: env or 0)')
    r.add_argument('--no-ripple', action='store_true', help='switch the torque ripple off')
    r.add_argument('--hardware', default='emulator', choices=('emulator', 'driver'),
                   help='emulator: the sim_node; driver: driver_node talking to a board')
    r.add_argument('--port', help='driver: board port (/dev/ttyUSB0, udp:HOST:PORT); default: '
                                  'an emulated board on a pseudo-terminal')
    r.add_argument('--board-args', help='driver: extra options of the emulated board, e.g. '
                                        '"--crc-error-rate 0.01"')
    r.add_argument('--rt-priority', type=int, default=50, metavar='N',
                   help='realtime: SCHED_FIFO priority (1..99) of the hardware and controller '
                        'processes; 0 = normal scheduling (default %(default)s)')
    r.add_argument('--compose', action='store_true',
                   help='all nodes in one process on one executor (rig_container); the same '
                        'topics and bags, faster')
    r.add_argument('--stall-timeout', type=float, default=10.0,
                   help='stop the run when the hardware makes no progress this long [s]')
    r.add_argument('--inject', metavar='delay=S,jitter=S,drop=P',
                   help='relay setpoints through a fault injector (latency, jitter, drops)')
    r.add_argument('--nominal', metavar='FILE',
                   help="the controller's nominal model from ./xytable identify --out FILE")
    r.set_defaults(func=cmd_run)

    i = sub.add_parser('identify', help="identify the rig's friction and inertia (Section 2.3)")
    i.add_argument('--hardware', default='emulator', choices=('emulator', 'driver'),
                   help='emulator: the sim_node; driver: driver_node talking to a board')
    i.add_argument('--port', help='driver: board port; default: an emulated board')
    i.add_argument('--mode', default='lockstep', choices=('lockstep', 'realtime'),
                   help='sample clock (default lockstep)')
    i.add_argument('--axis', default='both', choices=('x', 'y', 'both'), help='axes to identify')
    i.add_argument('--out', metavar='FILE', help='nominal-model YAML to write (default '
                   '<bag>_nominal.yaml); the report and figures go beside it')
    i.add_argument('--bag', help='bag directory to create (default runs/<time>_identify_...)')
    i.add_argument('--sample-rate', type=float, default=DEFAULT_SAMPLE_RATE_HZ, help=RATE_HELP)
    i.add_argument('--seed', type=int, default=1, help='torque-ripple seed of the emulator')
    i.add_argument('--no-ripple', action='store_true', help='switch the torque ripple off')
    i.add_argument('--set', action='append', metavar='NODE.PARAM=VALUE',
                   help='override a node parameter (hw_sim, identify, recorder), e.g. '
                        'identify.experiment.x.repeats=6')
    i.add_argument('--domain-id', type=int, help='ROS_DOMAIN_ID (default: env or 0)')
    i.add_argument('--rt-priority', type=int, default=50, metavar='N',
                   help='realtime: SCHED_FIFO priority of the sample loop (0 = off)')
    i.set_defaults(func=cmd_identify)

    a = sub.add_parser('analyze', help='per-cycle tracking error and figures from bags')
    a.add_argument('bags', nargs='+', metavar='BAG')
    a.add_argument('--json', action='store_true', help='print JSON (one object per bag)')
    a.add_argument('--plot', metavar='DIR', help='write PNG figures into DIR')
    a.add_argument('--cycle', type=int, default=2, help='cycle for the figures and comparison')
    a.set_defaults(func=cmd_analyze)

    rp = sub.add_parser('replay', help='publish a bag back onto ROS topics with /clock')
    rp.add_argument('bag', metavar='BAG')
    rp.add_argument('--rate', type=float, default=1.0, help='playback rate factor')
    rp.add_argument('--loop', action='store_true', help='repeat forever')
    rp.add_argument('--topics', nargs='+', help='only these topics')
    rp.add_argument('--wait-for-subscribers', type=int, default=0, metavar='N',
                    help='start once every replayed topic has N subscribers (at most 30 s)')
    rp.set_defaults(func=cmd_replay)

    rep = sub.add_parser('repair', help='make a bag readable again after a crash')
    rep.add_argument('bag', metavar='BAG')
    rep.set_defaults(func=cmd_repair)

    rr = sub.add_parser('reproduce', help="the paper's simulation cases, a report and figures")
    rr.add_argument('--out', help='output directory (default runs/reproduction)')
    rr.add_argument('--seeds', type=int, default=3, help='torque-ripple seeds per case')
    rr.add_argument('--sample-rate', type=float, default=DEFAULT_SAMPLE_RATE_HZ, help=RATE_HELP)
    rr.add_argument('--quick', action='store_true', help='one seed, short runs (for the tests)')
    rr.add_argument('--jobs', type=int, help='parallel runs (default: one per two cores)')
    rr.add_argument('--processes', action='store_true',
                    help='one process per node instead of the composed rig (same results, slower)')
    rr.add_argument('--overwrite', action='store_true', help='replace the bags of an earlier run in --out')
    rr.set_defaults(func=cmd_reproduce)

    b = sub.add_parser('bench', help='performance: cores, lockstep, realtime, bags')
    b.add_argument('--json', action='store_true', help='print one JSON object')
    b.add_argument('--quick', action='store_true', help='shorter runs (for the tests)')
    b.add_argument('--realtime-study', action='store_true',
                   help='realtime/lockstep tracking ratio over scenarios, seeds, 1 kHz and the '
                        'driver path (about 10 min)')
    b.add_argument('--seeds', type=int, default=3, help='--realtime-study: seeds 1..N')
    b.add_argument('--document', metavar='FILE', help='write BENCHMARKS.md (tables and prose) to FILE')
    b.add_argument('--study-json', metavar='FILE', help='--document: a saved --realtime-study --json')
    b.add_argument('--results-json', metavar='FILE', help='use saved bench --json results instead '
                   'of measuring')
    b.set_defaults(func=cmd_bench)

    t = sub.add_parser('test', help='run the whole test suite (pytest)')
    t.add_argument('pytest_args', nargs=argparse.REMAINDER, help='passed to pytest')
    t.set_defaults(func=cmd_test)

    sw = sub.add_parser('sweep', help='grid/random sweep of the closed loop on Dask')
    sw.add_argument('spec', metavar='SPEC.yaml', help='sweep spec (src/xytable_bringup/sweeps/)')
    sw.add_argument('--workers', type=int, help='embedded LocalCluster workers (default: cores)')
    sw.add_argument('--scheduler', metavar='ADDRESS', help='an existing Dask scheduler, e.g. '
                    'tcp://10.0.0.5:8786 (its workers run in this workspace\'s environment: '
                    '. tools/bootstrap.sh; xytable_env; dask worker ADDRESS)')
    sw.add_argument('--quick', action='store_true', help="the spec's quick: subset (smoke test)")
    sw.add_argument('--out', help='output directory (default runs/sweeps/<spec name>)')
    sw.add_argument('--no-progress', action='store_true', help='no progress bar')
    sw.set_defaults(func=cmd_sweep)
    st = sub.add_parser('study', help='the adaptation study and the floor ablation (docs/adaptation/)')
    st.add_argument('--out', help='report directory (default docs/adaptation)')
    st.add_argument('--workers', type=int, help='Dask workers of the sweeps (default: cores)')
    st.add_argument('--seeds', type=int, default=20, help='seeds of the ablation (default 20)')
    st.set_defaults(func=cmd_study)
    lk = sub.add_parser('lock', help='regenerate requirements-lock.txt from the venv')
    lk.set_defaults(func=cmd_lock)
    return p


def main(argv=None) -> int:
    """Entry point of ./xytable."""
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
