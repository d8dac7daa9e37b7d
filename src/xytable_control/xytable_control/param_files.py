"""The control nodes' files (pure): ROS 2 parameter files read as dotted names, the packaged
YAML of this package's config/, a YAML file with errors that name it, and the 18-parameter
vector a run saves and a later run starts from."""
from __future__ import annotations

import os
from typing import Any, Mapping

import yaml

from xytable_control.friction_model import N_PARAMS


def flatten(tree: Mapping[str, Any], prefix: str = '') -> dict[str, Any]:
    """Nested mapping -> dotted names."""
    out: dict[str, Any] = {}
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, Mapping):
            out.update(flatten(value, name + '.'))
        else:
            out[name] = value
    return out


def load_param_file(path: str, node_name: str) -> dict[str, Any]:
    """Read a ROS 2 parameter file and return the node's parameters as dotted names."""
    if not os.path.isfile(path):
        raise FileNotFoundError(f'parameter file {path} does not exist')
    with open(path, encoding='utf-8') as fh:
        try:
            data = yaml.safe_load(fh)
        except yaml.YAMLError as exc:
            raise ValueError(f'parameter file {path} is not valid YAML: {exc}') from None
    if not isinstance(data, Mapping) or node_name not in data or \
            'ros__parameters' not in (data[node_name] or {}):
        raise ValueError(f'parameter file {path} has no "{node_name}: ros__parameters:" section')
    return flatten(data[node_name]['ros__parameters'])


def package_config(name: str) -> str:
    """Path of a YAML in this package's config/ (installed share/ or source tree)."""
    try:
        from ament_index_python.packages import get_package_share_directory
        path = os.path.join(get_package_share_directory('xytable_control'), 'config', name)
        if os.path.isfile(path):
            return path
    except Exception:  # noqa: BLE001 - no ament index: fall back to the source tree
        pass
    return os.path.normpath(os.path.join(os.path.dirname(__file__), '..', 'config', name))


def read_yaml(path: str, what: str, hint: str = '') -> Any:
    """A YAML file's content; FileNotFoundError / ValueError naming ``what`` and the path."""
    if not os.path.isfile(path):
        raise FileNotFoundError(f'{what} {path} does not exist{hint}')
    with open(path, encoding='utf-8') as fh:
        try:
            return yaml.safe_load(fh)
        except yaml.YAMLError as exc:
            raise ValueError(f'{what} {path} is not valid YAML: {exc}') from None


def load_parameter_vector(path: str) -> tuple[float, ...]:
    """Read an 18-parameter file written by :func:`save_parameter_vector`."""
    data = read_yaml(path, 'initial_parameters_file')
    values = data.get('parameters') if isinstance(data, Mapping) else None
    if not isinstance(values, list) or len(values) != N_PARAMS:
        raise ValueError(f'initial_parameters_file {path}: needs a list "parameters" of '
                         f'{N_PARAMS} numbers')
    return tuple(float(v) for v in values)


def save_parameter_vector(path: str, theta: list[float], names: list[str], info: Mapping[str, Any]) -> None:
    """Write the adapted parameters (and their names) so that a later run can start from them."""
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = path + '.tmp'
    with open(tmp, 'w', encoding='utf-8') as fh:
        yaml.safe_dump({'parameters': [float(v) for v in theta], 'names': list(names),
                        **dict(info)}, fh, sort_keys=False)
    os.replace(tmp, path)
