"""The paper's experiments as named scenarios: data, one YAML file per case in
``src/xytable_bringup/scenarios/`` (installed to ``share/xytable_bringup/scenarios``), read by
``./xytable run --scenario`` and by ``ros2 launch xytable_bringup rig.launch.py scenario:=``.
A file holds its ``description``, its place in listings (``order``), ``default: true`` for the
headline experiment, and ``controller:`` overrides of the controller's packaged parameters,
checked against the controller's schema. Pure (no rclpy)."""
from __future__ import annotations

import functools
import glob
import os

import yaml


def scenario_dir() -> str:
    """Where the scenario files are (the installed share directory)."""
    from ament_index_python.packages import get_package_share_directory
    return os.path.join(get_package_share_directory('xytable_bringup'), 'scenarios')


@functools.lru_cache(maxsize=None)
def _read(folder: str) -> tuple[dict[str, tuple[str, dict]], str | None]:
    """Every scenario file of ``folder`` read once: (name -> (description, controller
    overrides) in listing order, the name marked ``default: true``)."""
    found = []
    for path in glob.glob(os.path.join(folder, '*.yaml')):
        with open(path, encoding='utf-8') as fh:
            data = yaml.safe_load(fh) or {}
        if not isinstance(data.get('controller'), dict) or not data.get('description'):
            raise ValueError(f'scenario file {path}: needs "description:" and a "controller:" '
                             'mapping of controller parameter overrides')
        found.append((int(data.get('order', 1000)), os.path.basename(path)[:-5],
                      str(data['description']), dict(data['controller']),
                      bool(data.get('default', False))))
    if not found:
        raise ValueError(f'no scenario files (*.yaml) in {folder}; is xytable_bringup built?')
    found.sort()
    default = next((name for _, name, _, _, is_default in found if is_default), None)
    return {name: (desc, ctl) for _, name, desc, ctl, _ in found}, default


def load_scenarios(directory: str | None = None) -> dict[str, tuple[str, dict]]:
    """name -> (description, controller overrides), in listing order; ValueError naming a
    malformed file."""
    return _read(directory or scenario_dir())[0]


def default_scenario() -> str:
    """The scenario marked ``default: true`` (the headline experiment)."""
    folder = scenario_dir()
    default = _read(folder)[1]
    if default is None:
        raise ValueError(f'no scenario in {folder} says "default: true"')
    return default


def scenario_overrides(name: str) -> dict:
    """Controller overrides of a scenario; ValueError listing the known names otherwise."""
    scenarios = load_scenarios()
    if name not in scenarios:
        raise ValueError(f'unknown scenario {name!r}; known: {", ".join(scenarios)} '
                         '(./xytable run --list)')
    return dict(scenarios[name][1])
