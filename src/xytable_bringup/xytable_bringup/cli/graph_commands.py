"""The commands of one experiment through the graph and of its bags: run, frf, identify,
analyze, repair, replay."""
from __future__ import annotations

import os
import subprocess
import sys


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
