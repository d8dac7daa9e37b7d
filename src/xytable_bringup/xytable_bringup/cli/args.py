"""The command line of ./xytable: one parser per subcommand group (the commands are in
:mod:`xytable_bringup.cli`)."""
from __future__ import annotations

import argparse

from xytable_bringup.graph import hardware_kinds as HW
from xytable_contract.codes import DEFAULT_SAMPLE_RATE_HZ, SAMPLE_RATE_MAX_HZ, SAMPLE_RATE_MIN_HZ

RATE_HELP = f'sample rate [Hz], {SAMPLE_RATE_MIN_HZ:g}..{SAMPLE_RATE_MAX_HZ:g}'
PLANT_HELP = ('the emulated table: appendix (the paper\'s simulation model, the default) or rig '
              '(with the real rig\'s dynamics: xytable_hw_sim/config/plants/rig.yaml); also '
              'through a driver\'s emulated board')


CPU_LATENCY_HELP = ('realtime: while the run lasts, keep the CPUs out of idle states slower '
                    'than US microseconds to leave (/dev/cpu_dma_latency, as cyclictest '
                    'does): wake-ups on time; -1 = leave idling to the OS (default %(default)s)')


def _add_hardware(parser) -> None:
    """--hardware (the kinds of xytable_bringup.graph.hardware_kinds) and --port."""
    parser.add_argument('--hardware', default=HW.DEFAULT, choices=HW.names(),
                        help=HW.help_text().replace('%', '%%'))
    parser.add_argument('--port', help=f'{HW.board_kinds()}: board port (/dev/ttyUSB0, '
                                       'udp:HOST:PORT); default: an emulated board on a '
                                       'pseudo-terminal')


def add_run(sub, cmd: dict) -> None:
    """./xytable run: one experiment through the node graph."""
    from xytable_bringup.graph.scenarios import default_scenario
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
    _add_hardware(r)
    r.add_argument('--board-args', help='a kind with a board, and no --port: extra options of '
                                        'the emulated board, e.g. "--crc-error-rate 0.01"')
    r.add_argument('--rt-priority', type=int, default=50, metavar='N',
                   help='realtime: SCHED_FIFO priority (1..99) of the hardware and controller '
                        'processes; 0 = normal scheduling (default %(default)s)')
    r.add_argument('--cpu-latency-us', type=int, default=0, metavar='US', help=CPU_LATENCY_HELP)
    r.add_argument('--compose', action='store_true',
                   help='all nodes in one process on one executor (rig_container); the same '
                        'topics and bags, faster')
    r.add_argument('--live', nargs='?', type=int, const=8765, default=0, metavar='PORT',
                   help='serve the run live over the Foxglove WebSocket protocol on '
                        'ws://127.0.0.1:PORT (default 8765): Foxglove or Lichtblick, layout '
                        'docs/foxglove/xytable_layout.json')
    r.add_argument('--stall-timeout', type=float, default=10.0,
                   help='stop the run when the hardware makes no progress this long [s]')
    r.add_argument('--inject', metavar='delay=S,jitter=S,drop=P',
                   help='relay setpoints through a fault injector (latency, jitter, drops)')
    r.add_argument('--nominal', metavar='FILE',
                   help="the controller's nominal model from ./xytable identify --out FILE")
    r.add_argument('--plant', default='appendix', help=PLANT_HELP)
    r.set_defaults(func=cmd['run'])


def add_identify(sub, cmd: dict) -> None:
    """./xytable identify: the rig's friction and inertia."""
    i = sub.add_parser('identify', help="identify the rig's friction and inertia (Section 2.3)")
    _add_hardware(i)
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
    i.add_argument('--cpu-latency-us', type=int, default=0, metavar='US', help=CPU_LATENCY_HELP)
    i.add_argument('--plant', default='appendix', help=PLANT_HELP)
    i.set_defaults(func=cmd['identify'])


def add_frf(sub, cmd: dict) -> None:
    """./xytable frf: the plant's frequency response, as a rig is onboarded."""
    f = sub.add_parser('frf', help="the plant's frequency response, margins of the controller",
                       description='Constant-velocity strokes under a stabilising PD with a '
                       'multisine force at the DA input, through the graph (a node in the '
                       "controller's place); the plant's FRF by the closed-loop indirect method, "
                       'Bode plots, a fitted model, and the loop margins of the controller as '
                       'configured (controller.yaml, --set controller.* over it).')
    _add_hardware(f)
    f.add_argument('--plant', default='appendix', help=PLANT_HELP)
    f.add_argument('--axis', default='y', choices=('x', 'y', 'both'), help='axes to measure')
    f.add_argument('--mode', default='lockstep', choices=('lockstep', 'realtime'))
    f.add_argument('--out', metavar='DIR', help='report directory (default <bag>_frf)')
    f.add_argument('--bag', help='bag directory to create (default runs/<time>_frf_...)')
    f.add_argument('--sample-rate', type=float, default=DEFAULT_SAMPLE_RATE_HZ, help=RATE_HELP)
    f.add_argument('--seed', type=int, default=1, help='torque-ripple seed of the emulator')
    f.add_argument('--no-ripple', action='store_true', help='switch the torque ripple off')
    f.add_argument('--set', action='append', metavar='NODE.PARAM=VALUE',
                   help='override a parameter: hw_sim, frf (the experiment: frf.period_s=4), '
                        'recorder, or controller (the controller the margins are for)')
    f.add_argument('--domain-id', type=int, help='ROS_DOMAIN_ID (default: env or 0)')
    f.add_argument('--rt-priority', type=int, default=50, metavar='N')
    f.add_argument('--cpu-latency-us', type=int, default=0, metavar='US', help=CPU_LATENCY_HELP)
    f.set_defaults(func=cmd['frf'])


def add_data(sub, cmd: dict) -> None:
    """The bag commands: analyze, replay, repair."""
    a = sub.add_parser('analyze', help='per-cycle tracking error and figures from bags')
    a.add_argument('bags', nargs='+', metavar='BAG')
    a.add_argument('--json', action='store_true', help='print JSON (one object per bag)')
    a.add_argument('--plot', metavar='DIR', help='write PNG figures into DIR')
    a.add_argument('--cycle', type=int, default=2, help='cycle for the figures and comparison')
    a.set_defaults(func=cmd['analyze'])

    rp = sub.add_parser('replay', help='publish a bag back onto ROS topics with /clock')
    rp.add_argument('bag', metavar='BAG')
    rp.add_argument('--rate', type=float, default=1.0, help='playback rate factor')
    rp.add_argument('--loop', action='store_true', help='repeat forever')
    rp.add_argument('--topics', nargs='+', help='only these topics')
    rp.add_argument('--wait-for-subscribers', type=int, default=0, metavar='N',
                    help='start once every replayed topic has N subscribers (at most 30 s)')
    rp.set_defaults(func=cmd['replay'])

    rep = sub.add_parser('repair', help='make a bag readable again after a crash')
    rep.add_argument('bag', metavar='BAG')
    rep.set_defaults(func=cmd['repair'])


def add_experiments(sub, cmd: dict) -> None:
    """The experiments: reproduce, bench, sweep, study."""
    rr = sub.add_parser('reproduce', help="the paper's simulation cases, a report and figures")
    rr.add_argument('--out', help='output directory (default runs/reproduction)')
    rr.add_argument('--seeds', type=int, default=3, help='torque-ripple seeds per case')
    rr.add_argument('--sample-rate', type=float, default=DEFAULT_SAMPLE_RATE_HZ, help=RATE_HELP)
    rr.add_argument('--quick', action='store_true', help='one seed, short runs (for the tests)')
    rr.add_argument('--jobs', type=int, help='parallel runs (default: one per two cores)')
    rr.add_argument('--processes', action='store_true',
                    help='one process per node instead of the composed rig (same results, slower)')
    rr.add_argument('--overwrite', action='store_true', help='replace the bags of an earlier run in --out')
    rr.add_argument('--plant', default='appendix',
                    help='appendix: the paper\'s simulation cases (Figs. 3-7, default); rig: its '
                         'experiments (Figs. 8-12) on the rig plant, with the adaptation\'s '
                         'stability map on both plants (default out runs/experiments)')
    rr.set_defaults(func=cmd['reproduce'])

    b = sub.add_parser('bench', help='performance: cores, lockstep, realtime, bags')
    b.add_argument('--json', action='store_true', help='print one JSON object')
    b.add_argument('--quick', action='store_true', help='shorter runs (for the tests)')
    b.add_argument('--realtime-study', action='store_true',
                   help='realtime/lockstep tracking ratio over scenarios, seeds, 1 kHz and the '
                        'driver path (about 10 min)')
    b.add_argument('--seeds', type=int, default=3, help='--realtime-study: seeds 1..N')
    b.add_argument('--document', metavar='FILE', help='write the document of this invocation '
                   '(BENCHMARKS.md; with --realtime-study docs/realtime_study.md) to FILE')
    b.add_argument('--results-json', metavar='FILE', help='use the saved --json results of one '
                   'invocation (bench or --realtime-study) instead of measuring')
    b.set_defaults(func=cmd['bench'])

    sw = sub.add_parser('sweep', help='grid/random sweep of the closed loop on Dask')
    sw.add_argument('spec', metavar='SPEC.yaml', help='sweep spec (src/xytable_bringup/sweeps/)')
    sw.add_argument('--workers', type=int, help='embedded LocalCluster workers (default: cores)')
    sw.add_argument('--scheduler', metavar='ADDRESS', help='an existing Dask scheduler, e.g. '
                    'tcp://10.0.0.5:8786, started with ./xytable dask scheduler (its workers: '
                    './xytable dask worker ADDRESS, in a checkout of the same commit)')
    sw.add_argument('--quick', action='store_true', help="the spec's quick: subset (smoke test)")
    sw.add_argument('--out', help='output directory (default runs/sweeps/<spec name>)')
    sw.add_argument('--no-progress', action='store_true', help='no progress bar')
    sw.set_defaults(func=cmd['sweep'])

    st = sub.add_parser('study', help='the adaptation study and the floor ablation (docs/adaptation/)')
    st.add_argument('--out', help='report directory (default docs/adaptation)')
    st.add_argument('--workers', type=int, help='Dask workers of the sweeps (default: cores)')
    st.add_argument('--seeds', type=int, default=20, help='seeds of the ablation (default 20)')
    st.set_defaults(func=cmd['study'])


def add_cluster(sub, cmd: dict) -> None:
    """The Dask cluster of ./xytable sweep and study, in this workspace's environment."""
    d = sub.add_parser('dask', help="a Dask scheduler or worker for sweeps, in this "
                       "workspace's environment",
                       description='A Dask scheduler or worker that can run the sweep points '
                       '(it imports the workspace\'s packages: a plain `dask scheduler` '
                       'cannot). Any further arguments go to dask\'s own command.')
    d.add_argument('role', choices=('scheduler', 'worker'))
    d.add_argument('address', nargs='?', help='worker: the scheduler, e.g. tcp://10.0.0.5:8786')
    d.add_argument('dask_args', nargs=argparse.REMAINDER,
                   help='passed to dask scheduler / dask worker (e.g. --port 8786, --nworkers 4)')
    d.set_defaults(func=cmd['dask'])


def add_tools(sub, cmd: dict) -> None:
    """The workspace: test, lock."""
    t = sub.add_parser('test', help='run the whole test suite (pytest)')
    t.add_argument('pytest_args', nargs=argparse.REMAINDER, help='passed to pytest')
    t.set_defaults(func=cmd['test'])

    lk = sub.add_parser('lock', help='regenerate requirements-lock.txt from the venv')
    lk.set_defaults(func=cmd['lock'])


def parse_inject(text: str | None) -> dict:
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
