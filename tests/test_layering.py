"""The house's arrows: the pure cores import without ROS, and the emulator, the driver and the
controller do not import one another (they meet in xytable_contract and the messages)."""
import ast
import os
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from helpers.cli import ROOT

SRC = os.path.join(ROOT, 'src')
# modules that are pure by design (no rclpy, no message classes)
PURE = [
    'xytable_contract.topics', 'xytable_contract.codes', 'xytable_contract.wire',
    'xytable_contract.params', 'xytable_contract.run_gate', 'xytable_hw_sim.emulator',
    'xytable_driver.board_session', 'xytable_hw_sim.params', 'xytable_driver.params',
    'xytable_bag.params', 'xytable_control.settings', 'xytable_control.schemas',
    'xytable_hw_sim.status', 'xytable_bringup.graph.run_params', 'xytable_bag.cdr_peek',
    'xytable_hw_sim.rig_params', 'xytable_control.controller_config',
    'xytable_common.scheduling',
    'xytable_hw_sim.plant', 'xytable_hw_sim.amplifier', 'xytable_hw_sim.sample_clock',
    'xytable_hw_sim.table2', 'xytable_hw_sim.board',
    'xytable_control.trajectory', 'xytable_control.kalman', 'xytable_control.friction_model',
    'xytable_control.controller', 'xytable_control.input_gate', 'xytable_control.safety',
    'xytable_control.reference_buffer', 'xytable_control.adaptation',
    'xytable_control.identification', 'xytable_control.identify_settings',
    'xytable_analysis.identify', 'xytable_analysis.identify_report',
    'xytable_analysis.bag_io', 'xytable_analysis.metrics', 'xytable_analysis.fast_decode',
    'xytable_bag.typestore',
    'xytable_bringup.engine.headless', 'xytable_bringup.engine.headless_jit', 'xytable_bringup.graph.scenarios',
    'xytable_bringup.experiments.sweep',
    'xytable_contract.commander', 'xytable_hw_sim.rig_dynamics', 'xytable_hw_sim.plants',
    'xytable_control.frf_experiment', 'xytable_control.linear_loop', 'xytable_analysis.frf',
    'xytable_analysis.frf_report', 'xytable_bringup.experiments.cluster', 'xytable_bringup.bench.runs',
    'xytable_bringup.experiments.rig', 'xytable_bringup.experiments.rig_report',
    'xytable_bringup.graph.hardware_kinds', 'xytable_hw_replay.params', 'xytable_hw_replay.recording',
    'xytable_hw_replay.replay_plant', 'xytable_control.compiled', 'xytable_control.compiled_kernels',
    'xytable_control.handling', 'xytable_hw_sim.plant_kernels', 'xytable_hw_sim.emulator_kernels',
    'xytable_hw_sim.fast_plant', 'xytable_hw_sim.emulator_control',
    'xytable_control.identification_config', 'xytable_hw_sim.appendix_axis',
    'xytable_hw_sim.rig_effects', 'xytable_control.param_files',
    'xytable_bringup.experiments.sweep_spec',
]
# package -> packages whose modules it must not import
FORBIDDEN = {
    'xytable_hw_sim': {'xytable_driver', 'xytable_control', 'xytable_hw_replay'},
    'xytable_driver': {'xytable_hw_sim', 'xytable_control', 'xytable_hw_replay'},
    'xytable_control': {'xytable_hw_sim', 'xytable_driver', 'xytable_hw_replay'},
    # a kind built on the emulator's node: the emulator, never the driver or the controller
    'xytable_hw_replay': {'xytable_driver', 'xytable_control', 'xytable_bringup'},
    'xytable_contract': {'xytable_hw_sim', 'xytable_driver', 'xytable_control', 'xytable_common',
                         'xytable_bag', 'xytable_analysis', 'xytable_bringup', 'rclpy'},
}


@pytest.mark.parametrize('module', PURE)
def test_pure_core_imports_without_rclpy(module):
    code = ('import sys\nfor name in ("rclpy", "rosidl_runtime_py", "xytable_msgs"):\n'
            '    sys.modules[name] = None\n'
            f'import {module}\n')
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, f'{module} needs ROS:\n{proc.stderr[-1500:]}'


def _imports(path):
    tree = ast.parse(open(path, encoding='utf-8').read(), path)
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name.split('.')[0]
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            yield node.module.split('.')[0]


@pytest.mark.parametrize('package', sorted(FORBIDDEN))
def test_no_cross_imports(package):
    bad = []
    for folder, _dirs, files in os.walk(os.path.join(SRC, package)):
        for name in files:
            if name.endswith('.py'):
                path = os.path.join(folder, name)
                bad += [f'{os.path.relpath(path, SRC)} imports {m}'
                        for m in _imports(path) if m in FORBIDDEN[package]]
    deps = {e.text for e in ET.parse(os.path.join(SRC, package, 'package.xml')).getroot()
            if e.tag.endswith('depend')}
    bad += [f'{package}/package.xml depends on {d}' for d in deps & FORBIDDEN[package]]
    assert not bad, '\n'.join(bad)


def test_topic_names_are_spelled_once():
    """Rig topic names appear as string literals only in xytable_contract."""
    literals = ('table/encoder', 'table/setpoint', 'table/truth', 'trajectory/reference',
                'controller/state', 'trajectory/request', 'recorder/progress')
    bad = []
    for folder, _dirs, files in os.walk(SRC):
        if os.sep + 'test' in folder or 'xytable_contract' in folder:
            continue
        for name in files:
            if not name.endswith('.py'):
                continue
            path = os.path.join(folder, name)
            tree = ast.parse(open(path, encoding='utf-8').read(), path)
            for node in ast.walk(tree):
                if isinstance(node, ast.Constant) and isinstance(node.value, str) \
                        and node.value.strip('/') in literals:
                    bad.append(f'{os.path.relpath(path, SRC)}:{node.lineno} {node.value!r}')
    assert not bad, '\n'.join(bad)


def test_contract_codes_match_the_messages():
    from xytable_contract import codes
    from xytable_msgs.msg import ControllerState, EncoderSample, ReferenceSample
    assert (EncoderSample.STATUS_OK, EncoderSample.STATUS_FAULT, EncoderSample.STATUS_FINISHED) \
        == (codes.ENCODER_OK, codes.ENCODER_FAULT, codes.ENCODER_FINISHED)
    assert ControllerState.MODE_IDENTIFY == codes.CONTROLLER_MODE_IDENTIFY
    assert (ControllerState.STATUS_OK, ControllerState.STATUS_HOLD,
            ControllerState.STATUS_STOPPED) == (codes.CONTROLLER_OK, codes.CONTROLLER_HOLD,
                                                codes.CONTROLLER_STOPPED)
    assert (ReferenceSample.PHASE_RUN_IN, ReferenceSample.PHASE_PATH, ReferenceSample.PHASE_HOLD) \
        == (codes.REFERENCE_RUN_IN, codes.REFERENCE_PATH, codes.REFERENCE_HOLD)


def test_absolute_topic_names():
    from xytable_contract.topics import absolute
    assert absolute('table/encoder') == '/table/encoder'
    assert absolute('table/encoder', '/rig2') == '/rig2/table/encoder'
    assert absolute('table/encoder', 'rig2/') == '/rig2/table/encoder'
    assert absolute('/clock', '/rig2') == '/clock'


def test_both_hardware_implementations_report_the_contracts_status_keys():
    """The emulator's and the driver's /diagnostics status carry every key of
    xytable_contract.codes.HARDWARE_KEYS (what the supervisor and the analysis read)."""
    from xytable_contract import wire
    from xytable_contract.codes import HARDWARE_KEYS
    from xytable_contract.run_gate import RunGate
    from xytable_driver.board_session import BoardSession
    from xytable_hw_sim.amplifier import AmplifierStage
    from xytable_hw_sim.plant import XYTablePlant
    from xytable_hw_sim.rig_params import RigParams
    from xytable_hw_sim.emulator import Emulator
    from xytable_hw_sim.table2 import table2_axes
    plant = XYTablePlant(RigParams(*table2_axes(), 0.005), 1, (0.8, 0.8))
    gate = RunGate(max_samples=0, lag_limit=0, recorder_timeout_s=1.0, start_timeout_s=1.0,
                   created_s=0.0)
    _, _, emulator = Emulator(
        plant=plant, travel=(0.3, 1.3, 0.3, 1.3), amp=AmplifierStage(timeout_samples=4),
        mode='realtime', dt=0.005, gate=gate, lockstep_timeout_s=1.0, linger_s=0.5,
        now=lambda: 0.0, wall_ns=lambda: 0, publish=lambda: None, diagnostics=lambda: None,
        log=lambda *_: None).diagnostic_values(None)
    _, _, driver = BoardSession(gate=gate, board_timeout_s=1.0, now=0.0).status(
        wire.FrameParser(), 'realtime', 'pty')
    for values in (emulator, driver):
        assert set(HARDWARE_KEYS) <= set(values), set(HARDWARE_KEYS) - set(values)


def _project_modules() -> dict[str, str]:
    """Every module of the project's packages (dotted name -> file)."""
    paths = {}
    for pkg in os.listdir(SRC):
        top = os.path.join(SRC, pkg, pkg)
        for folder, _dirs, files in os.walk(top) if os.path.isdir(top) else ():
            for name in files:
                if name.endswith('.py'):
                    rel = os.path.relpath(os.path.join(folder, name[:-3]), os.path.join(SRC, pkg))
                    paths[rel.replace(os.sep, '.').removesuffix('.__init__')] = \
                        os.path.join(folder, name)
    return paths


def _module_graph() -> dict[str, set[str]]:
    """Every project module -> the project modules it imports (at the top or in a function)."""
    paths = _project_modules()
    graph = {}
    for module, path in paths.items():
        deps = set()
        for node in ast.walk(ast.parse(open(path, encoding='utf-8').read(), path)):
            if isinstance(node, ast.ImportFrom) and node.module and not node.level:
                deps |= {n for n in [node.module, *(f'{node.module}.{a.name}' for a in node.names)]
                         if n in paths}
            elif isinstance(node, ast.Import):
                deps |= {a.name for a in node.names if a.name in paths}
        graph[module] = deps - {module}
    return graph


def _circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected sets of more than one module (Tarjan)."""
    index, low, stack, found = {}, {}, [], []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = stack[stack.index(v):]
            del stack[stack.index(v):]
            if len(comp) > 1:
                found.append(sorted(comp))
    for v in graph:
        if v not in index:
            visit(v)
    return found


def test_no_import_circle():
    """No two project modules import one another, directly or round a longer circle (a lazy
    import in a function counts: it is a circle all the same)."""
    graph = _module_graph()
    assert len(graph) > 100 and _circles({'a': {'b'}, 'b': {'a'}}) == [['a', 'b']]
    assert _circles(graph) == []


def _private_reads(tree) -> list[tuple[int, str]]:
    """``x._name``, x not self or cls, in a module where ``_name`` is not its own (an attribute
    it assigns on self or cls, or a function or class it defines): another module's private
    state. (What a class inherits, it uses on self: a base class's protected members.)"""
    own = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            own.add(node.name)
        elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store) \
                and isinstance(node.value, ast.Name) and node.value.id in ('self', 'cls'):
            own.add(node.attr)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            own.add(node.target.id)             # a dataclass's private field
    return [(node.lineno, node.attr) for node in ast.walk(tree)
            if isinstance(node, ast.Attribute) and node.attr.startswith('_')
            and not node.attr.startswith('__') and node.attr not in own
            and not (isinstance(node.value, ast.Name) and node.value.id in ('self', 'cls'))]


def test_no_private_attribute_of_another_module_is_read():
    """A module that needs another's state gets it through a public method (the compiled
    engine takes the cores' constants so), never by reading its private attributes."""
    assert _private_reads(ast.parse('plant._rng.random()')) == [(1, '_rng')]
    bad = []
    for folder, _dirs, files in os.walk(SRC):
        for name in files:
            if name.endswith('.py'):
                path = os.path.join(folder, name)
                tree = ast.parse(open(path, encoding='utf-8').read(), path)
                bad += [f'{os.path.relpath(path, SRC)}:{line} .{attr}'
                        for line, attr in _private_reads(tree)]
    assert not bad, '\n'.join(bad)


def _top_level_names(path: str) -> tuple[set[str], set[str]]:
    """(names a module defines at its top level, names it imports there)."""
    defined, imported = set(), set()
    tree = ast.parse(open(path, encoding='utf-8').read(), path)
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and node.col_offset == 0:
            defined.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)) and node.col_offset == 0:
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            defined |= {n.id for t in targets for n in ast.walk(t) if isinstance(n, ast.Name)}
    for node in tree.body:
        if isinstance(node, ast.ImportFrom):
            imported |= {a.asname or a.name for a in node.names}
    return defined, imported


def test_names_are_imported_from_their_home():
    """``from M import N`` names the module that defines N: never one that only imports it (a
    re-export is a second home a rename misses), nor one that has no N at all (the import
    fails only when the importing node starts)."""
    paths = _project_modules()
    names = {m: _top_level_names(p) for m, p in paths.items()}
    bad = []
    for root in (SRC, os.path.join(ROOT, 'tests')):
        for folder, _dirs, files in os.walk(root):
            for name in (n for n in files if n.endswith('.py')):
                path = os.path.join(folder, name)
                for node in ast.walk(ast.parse(open(path, encoding='utf-8').read(), path)):
                    if not (isinstance(node, ast.ImportFrom) and node.module in names):
                        continue
                    defined, imported = names[node.module]
                    bad += [f'{os.path.relpath(path, ROOT)}:{node.lineno} {node.module}.{a.name}'
                            for a in node.names if a.name not in defined
                            and f'{node.module}.{a.name}' not in paths]
    assert not bad, '\n'.join(bad)


# The rooms of xytable_bringup and the rooms each may import (docs/architecture.md).
ROOM_IMPORTS = {
    'graph': set(),                              # what a run is, and running it
    'engine': set(),                             # the cores in closed loop without ROS
    'experiments': {'graph', 'engine'},
    'bench': {'graph', 'engine'},
    'cli': {'graph', 'engine', 'experiments', 'bench'},
}


def test_the_rooms_of_bringup_import_only_the_rooms_below():
    top = os.path.join(SRC, 'xytable_bringup', 'xytable_bringup')
    rooms = {name for name in os.listdir(top) if os.path.isdir(os.path.join(top, name))
             and os.path.isfile(os.path.join(top, name, '__init__.py'))}
    assert rooms == set(ROOM_IMPORTS), rooms ^ set(ROOM_IMPORTS)
    loose = [n for n in os.listdir(top) if n.endswith('.py') and n != '__init__.py']
    assert not loose, f'modules outside the rooms: {loose}'
    bad = []
    for room in rooms:
        for name in (n for n in os.listdir(os.path.join(top, room)) if n.endswith('.py')):
            path = os.path.join(top, room, name)
            for node in ast.walk(ast.parse(open(path, encoding='utf-8').read(), path)):
                mods = ([node.module] if isinstance(node, ast.ImportFrom) and node.module
                        else [a.name for a in node.names] if isinstance(node, ast.Import) else [])
                for m in mods:
                    parts = m.split('.')
                    if parts[0] == 'xytable_bringup' and len(parts) > 1 and parts[1] != room \
                            and parts[1] not in ROOM_IMPORTS[room]:
                        bad.append(f'{room}/{name}:{node.lineno} imports {m}')
    assert not bad, '\n'.join(bad)


MODULE_LINES, FUNCTION_LINES = 300, 50
# a function over FUNCTION_LINES says why in its docstring with these words
LONG_ON_PURPOSE = "Over the house's 50 lines on purpose"


def test_modules_and_functions_are_short_or_say_why():
    """Every module of the packages within 300 lines, every function within 50, or a
    docstring that says why (a compiled mirror of a reference function, written out)."""
    long_modules, long_functions = [], []
    for module, path in sorted(_project_modules().items()):
        text = open(path, encoding='utf-8').read()
        tree = ast.parse(text, path)
        if len(text.splitlines()) > MODULE_LINES and \
                LONG_ON_PURPOSE not in (ast.get_docstring(tree) or ''):
            long_modules.append(f'{module}: {len(text.splitlines())} lines')
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                length = node.end_lineno - node.lineno + 1
                if length > FUNCTION_LINES and LONG_ON_PURPOSE not in (
                        ast.get_docstring(node) or ''):
                    long_functions.append(f'{module}.{node.name}: {length} lines')
    assert not long_modules and not long_functions, '\n'.join(long_modules + long_functions)
