"""The parameters of a run's nodes: ``--set`` parsed and checked against each node's typed
schema, the hardware's defaults and checks (from its package's schema), ``--nominal`` files,
and the parameter files the nodes are started with. Used by ./xytable run, ./xytable identify
and the launch file."""
from __future__ import annotations

import os

import yaml
from xytable_bag.params import RECORDER_NODE
from xytable_contract.codes import FRF_NODE, HARDWARE_NODE, IDENTIFY_NODE
from xytable_control.settings import CONTROLLER_NODE, TRAJECTORY_NODE

# --set NODE.PARAM=VALUE: the names a node answers to (hw_sim is the hardware, of any kind)
NODE_ALIASES = {'hw_sim': HARDWARE_NODE, 'sim': HARDWARE_NODE, 'hardware': HARDWARE_NODE,
                HARDWARE_NODE: HARDWARE_NODE,
                'controller': CONTROLLER_NODE, CONTROLLER_NODE: CONTROLLER_NODE,
                'trajectory': TRAJECTORY_NODE, TRAJECTORY_NODE: TRAJECTORY_NODE,
                'recorder': RECORDER_NODE, RECORDER_NODE: RECORDER_NODE,
                'identify': IDENTIFY_NODE, IDENTIFY_NODE: IDENTIFY_NODE,
                'frf': FRF_NODE, FRF_NODE: FRF_NODE}


def hardware_defaults(spec) -> dict:
    """The hardware's parameters before the run's options: the emulator's (one parameter
    file serves every kind: what a kind does not declare it ignores) and the defaults of the
    kind's own parameters."""
    from xytable_contract.params import defaults
    from xytable_hw_sim.params import packaged_defaults
    params = packaged_defaults()
    for name, value in defaults(hardware_schema(spec)).items():
        params.setdefault(name, value)
    return params


def hardware_schema(spec) -> list:
    """The typed schema of the run's hardware node: its kind's own; a kind with a board
    adds the emulator's sample-clock parameters (which a real board owns), and with an
    emulated board, the emulator's plant and the rig's effects it is started with."""
    from xytable_bringup.graph.hardware_kinds import hardware_kind
    kind = hardware_kind(spec.hardware)
    own = kind.own_schema()
    if not kind.board:
        return own
    from xytable_hw_sim.params import EMULATOR_PARAMS, emulator_schema
    if spec.port:                 # a real board: no plant to set
        return own + EMULATOR_PARAMS
    names = {p.name for p in own}
    return own + [p for p in emulator_schema() if p.name not in names]


def parse_sets(sets: list[str]) -> dict[str, dict]:
    """``node.param=value`` items -> {node name: {param: value}}; ValueError on bad keys."""
    out: dict[str, dict] = {}
    for item in sets:
        if '=' not in item or '.' not in item.split('=', 1)[0]:
            raise ValueError(f'--set {item!r}: expected node.param=value, e.g. '
                             'controller.adaptation.detune=2')
        key, raw = item.split('=', 1)
        node, param = key.split('.', 1)
        if node not in NODE_ALIASES:
            raise ValueError(f'--set {item!r}: unknown node {node!r}; known: hw_sim (the '
                             'hardware), controller, identify, frf, trajectory, recorder')
        try:
            value = yaml.safe_load(raw)
        except yaml.YAMLError:
            value = raw
        out.setdefault(NODE_ALIASES[node], {})[param] = value
    return out


def check_sets(sets: dict[str, dict], schemas: dict[str, list], what: str,
               elsewhere: str) -> dict[str, dict]:
    """Every --set names a node of this graph (else ``elsewhere`` has it), a parameter of its
    typed schema and a value the schema allows (the node's own message); ValueError otherwise.
    Returns the overrides as the nodes take them (an int given for a float made a float)."""
    from xytable_contract.params import check_overrides
    out = {}
    for node, given in sets.items():
        if node not in schemas:
            raise ValueError(f'--set: {node} is not part of {what}; it belongs to {elsewhere}')
        out[node] = check_overrides(node, schemas[node], given)
    return out


def nominal_overrides(path: str) -> dict:
    """The controller's ``nominal.<axis>.<key>`` parameters from a file of ./xytable identify
    (``nominal: {x: {...}, y: {...}}``; an axis it lacks keeps the packaged nominal)."""
    from xytable_control.friction_model import AxisNominal
    from xytable_control.param_files import read_yaml
    try:
        data = read_yaml(path, '--nominal', '; write one with ./xytable identify --out FILE')
    except FileNotFoundError as exc:
        raise ValueError(str(exc)) from None
    block = data.get('nominal') if isinstance(data, dict) else None
    if not isinstance(block, dict) or not set(block) <= {'x', 'y'} or not block:
        raise ValueError(f'--nominal {path}: needs a mapping "nominal:" with x: and/or y: '
                         '(as ./xytable identify writes it)')
    fields = set(AxisNominal.__dataclass_fields__)
    out = {}
    for axis, values in block.items():
        if not isinstance(values, dict) or set(values) != fields:
            raise ValueError(f'--nominal {path}: nominal.{axis} needs exactly '
                             f'{", ".join(sorted(fields))}')
        for key, value in values.items():
            if not isinstance(value, (int, float)) or value != value:
                raise ValueError(f'--nominal {path}: nominal.{axis}.{key} = {value!r} is not '
                                 'a number')
            out[f'nominal.{axis}.{key}'] = float(value)
    return out


def validate_hardware(spec, sim: dict) -> None:
    """The checks across the hardware's parameters: the emulator's schema's
    (xytable_hw_sim.params: every kind takes its sample clock, plant and travel limits), then
    the kind's own."""
    from xytable_bringup.graph.hardware_kinds import hardware_kind
    from xytable_hw_sim.params import validate
    validate(sim)
    hardware_kind(spec.hardware).check_params(sim)


class _ParamDumper(yaml.SafeDumper):
    """Quotes the strings that ROS' parameter parser reads as booleans (YAML 1.1: y, n,
    on, off, ...), which PyYAML writes bare: axes: y would reach a node as True."""


_BOOLISH = {'y', 'n', 'yes', 'no', 'on', 'off', 'true', 'false'}
_ParamDumper.add_representer(str, lambda d, v: d.represent_scalar(
    'tag:yaml.org,2002:str', v, style="'" if v.lower() in _BOOLISH else None))


def _write_params(folder: str, node: str, params: dict) -> str:
    path = os.path.join(folder, f'{node}.yaml')
    with open(path, 'w', encoding='utf-8') as fh:
        yaml.dump({node: {'ros__parameters': params}}, fh, Dumper=_ParamDumper, sort_keys=True)
    return path


def write_param_files(prep, folder: str) -> dict[str, str]:
    """Every node's parameter file (and the run description the recorder stores in the
    bag) in ``folder``; {node name: path}. Used by ./xytable run and the launch file."""
    info_path = os.path.join(folder, 'run_info.yaml')
    with open(info_path, 'w', encoding='utf-8') as fh:
        yaml.safe_dump(prep.info, fh, sort_keys=False)
    params = dict(prep.params)
    params[RECORDER_NODE] = dict(params[RECORDER_NODE], bag_path=os.path.abspath(prep.bag),
                                 run_info_file=info_path)
    return {node: _write_params(folder, node, p) for node, p in params.items()}
