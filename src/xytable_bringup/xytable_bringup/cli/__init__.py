"""The xytable project command (``./xytable``): dispatches subcommands (the commands are in
graph_commands, experiment_commands and tool_commands, their arguments in args).

Run ``./xytable --help`` for the list; each subcommand has its own ``--help``.
"""
from __future__ import annotations

import argparse
import sys

from xytable_bringup.cli import experiment_commands, graph_commands, tool_commands


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ./xytable."""
    from xytable_bringup.cli import args as cli_args
    p = argparse.ArgumentParser(
        prog='./xytable',
        description='xytable: an emulated XY-table rig (de Jager, adaptive extended friction '
                    'compensation) as a ROS 2 Jazzy node graph. The first call bootstraps the '
                    'workspace (venv, locked wheels, colcon build).')
    sub = p.add_subparsers(dest='command', metavar='COMMAND')
    cmd = {name[4:]: f for module in (graph_commands, experiment_commands, tool_commands)
           for name, f in vars(module).items() if name.startswith('cmd_')}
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
        if getattr(args, 'func', None) is not tool_commands.cmd_test:
            parser.error(f'unrecognized arguments: {" ".join(extra)}')
        args.pytest_args = list(args.pytest_args) + extra   # ./xytable test -q -k name
    if not getattr(args, 'func', None):
        parser.print_help()
        return 0
    return int(args.func(args))


if __name__ == '__main__':
    sys.exit(main())
