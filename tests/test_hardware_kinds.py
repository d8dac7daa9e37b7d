"""The hardware kinds' registry (xytable_bringup.graph.hardware_kinds): the only place a kind is
named, every entry complete, and the third kind (``recorded``: xytable_hw_replay, added as one
entry and its package) running the graph in lockstep, processes and composed."""
import ast
import os
import re

import numpy as np
import pytest
from helpers.cli import ROOT, xytable

from xytable_bringup.graph import hardware_kinds as HW

SRC = os.path.join(ROOT, 'src')
REGISTRY = os.path.join(SRC, 'xytable_bringup', 'xytable_bringup', 'graph', 'hardware_kinds.py')


def _sources():
    for folder, _dirs, files in os.walk(SRC):
        if os.sep + 'test' in folder:
            continue
        for name in files:
            if name.endswith('.py'):
                yield os.path.join(folder, name)


def _names_a_kind(value: str) -> bool:
    """A string that is a kind's name, or a list of names (``'a | b'``, ``'x,y,emulator'``)."""
    tokens = [t for t in re.split(r'\s*[|,]\s*', value.strip()) if t]
    if len(tokens) > 1 and not all(t.isidentifier() for t in tokens):
        return False
    return any(t in HW.KINDS for t in tokens)


def test_kind_names_are_spelled_only_in_the_registry():
    """No module outside the registry compares with, defaults to or lists a kind's name: the
    CLI, the run, the process list, the container, the launch file, the supervisor and the
    bench read the registry."""
    bad = []
    for path in _sources():
        if os.path.samefile(path, REGISTRY):
            continue
        tree = ast.parse(open(path, encoding='utf-8').read(), path)
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) \
                    and _names_a_kind(node.value):
                bad.append(f'{os.path.relpath(path, SRC)}:{node.lineno} {node.value!r}')
    assert not bad, '\n'.join(bad)


def test_the_check_finds_a_kind_name():
    """The test above can fail: it flags what it exists for."""
    assert _names_a_kind(HW.EMULATOR.name) and _names_a_kind(f'a | {HW.DRIVER.name}')
    assert _names_a_kind(f'recorder,controller,{HW.RECORDED.name}')
    assert not _names_a_kind("the emulator's plant") and not _names_a_kind('replay_bag')


@pytest.mark.parametrize('kind', list(HW.KINDS.values()), ids=list(HW.KINDS))
def test_every_entry_resolves(kind):
    """Its package is in the workspace and installs the executable; the node class imports
    and is a hardware node; the schema declares the hardware contract's parameters once."""
    from xytable_bringup.graph.nodes import executable
    from xytable_common.managed import ManagedHardware
    from xytable_contract.params import HARDWARE_PARAMS
    assert os.path.isfile(os.path.join(SRC, kind.package, 'package.xml'))
    assert os.access(executable(kind.package, kind.executable), os.X_OK)
    assert issubclass(kind.load_node_class(), ManagedHardware)
    names = [p.name for p in kind.own_schema()]
    assert len(names) == len(set(names)), 'a parameter declared twice'
    assert {p.name for p in HARDWARE_PARAMS} <= set(names)
    assert kind.summary and (not kind.check or callable(HW.resolve(kind.check)))


def test_the_cli_offers_exactly_the_registry():
    import argparse
    from xytable_bringup.cli import build_parser
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    action = next(a for a in sub.choices['run']._actions if a.dest == 'hardware')
    assert tuple(action.choices) == HW.names() and action.default == HW.DEFAULT
    with pytest.raises(ValueError, match='allowed ' + re.escape(HW.choices_text())):
        HW.hardware_kind('canbus')
    # a kind is not named like a command (./xytable replay publishes a bag; --hardware
    # recorded plays its encoder stream as the hardware)
    assert not set(HW.KINDS) & set(sub.choices)


def test_a_recorded_kind_without_a_bag_is_refused_before_anything_starts(ros_env, tmp_path):
    proc = xytable(['run', '--hardware', HW.RECORDED.name, '--cycles', '1',
                    '--bag', str(tmp_path / 'b')], ros_env)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert 'replay_bag is empty' in proc.stderr and '--set hw_sim.replay_bag=BAG' in proc.stderr
    proc = xytable(['run', '--hardware', HW.RECORDED.name, '--cycles', '1', '--bag',
                    str(tmp_path / 'c'), '--set', f'hw_sim.replay_bag={tmp_path / "none"}'],
                   ros_env)
    assert proc.returncode == 2 and 'no such bag' in proc.stderr, proc.stderr
    assert not os.path.exists(tmp_path / 'b') and not os.path.exists(tmp_path / 'c')


@pytest.mark.parametrize('compose', [False, True], ids=['processes', 'composed'])
def test_the_recorded_kind_drives_the_controller_as_the_recording_did(compose, reference_runs,
                                                                    ros_env, tmp_path):
    """A lockstep run on the third kind: the reference run's encoder stream replayed open loop
    gives the controller the same inputs, so it commands, estimates and reports what the
    recorded controller did, sample for sample (lockstep is deterministic); no truth."""
    from xytable_analysis.bag_io import load_run
    source = reference_runs['adaptive']
    bag = str(tmp_path / 'replay')
    xytable(['run', '--hardware', HW.RECORDED.name, '--cycles', '2', '--seed', '5', '--bag', bag,
             '--set', f'hw_sim.replay_bag={source}', *(['--compose'] if compose else [])],
            ros_env, check=True)
    rec, rep = load_run(source), load_run(bag)
    assert rep.info['hardware'] == HW.RECORDED.name
    assert rep.topics.get('/table/truth', 0) == 0 and rec.topics['/table/truth'] > 0
    np.testing.assert_array_equal(rep.encoder_sample, rec.encoder_sample)
    np.testing.assert_array_equal(rep.encoder_counts, rec.encoder_counts)
    np.testing.assert_array_equal(rep.state_sample, rec.state_sample)
    np.testing.assert_array_equal(rep.da_command, rec.da_command)
    np.testing.assert_array_equal(rep.parameters, rec.parameters)
    np.testing.assert_array_equal(rep.tracking_error, rec.tracking_error)
