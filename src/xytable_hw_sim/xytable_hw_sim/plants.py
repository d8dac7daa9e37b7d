"""Named plants: packaged sets of the emulator's plant parameters (``config/plants/NAME.yaml``,
a flat mapping of its ``plant.*`` and ``rig.*`` parameters), selected with ``--plant NAME``
wherever a run is started. ``appendix`` is the paper's simulation model (nothing changed);
``rig`` is the real rig's dynamics with the assumptions its file states. Pure (no rclpy)."""
from __future__ import annotations

import os

import yaml

DEFAULT_PLANT = 'appendix'


def plants_dir() -> str:
    """config/plants of the installed package (share/) or the source tree."""
    candidates = [os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'config',
                               'plants')]
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.insert(0, os.path.join(get_package_share_directory('xytable_hw_sim'),
                                          'config', 'plants'))
    except Exception:  # noqa: BLE001 - no ament index: the source tree's copy
        pass
    for path in candidates:
        if os.path.isdir(path):
            return os.path.normpath(path)
    raise FileNotFoundError('config/plants not found beside xytable_hw_sim nor in its share '
                            'directory; rebuild the workspace')


def plant_names() -> list[str]:
    return sorted(f[:-5] for f in os.listdir(plants_dir()) if f.endswith('.yaml'))


def named_plant(name: str) -> dict:
    """The emulator parameters of a named plant ({} for appendix); ValueError naming the
    known plants, or the parameter the file gets wrong (checked against the schema)."""
    from xytable_contract.params import check_overrides
    from xytable_hw_sim.params import emulator_schema
    names = plant_names()
    if name not in names:
        raise ValueError(f'--plant {name!r}: unknown plant; known: {", ".join(names)}')
    path = os.path.join(plants_dir(), f'{name}.yaml')
    with open(path, encoding='utf-8') as fh:
        data = yaml.safe_load(fh) or {}
    if not isinstance(data, dict):
        raise ValueError(f'{path}: expected a mapping of emulator parameters')
    bad = [k for k in data if not k.startswith(('plant.', 'rig.'))]
    if bad:
        raise ValueError(f'{path}: only plant.* and rig.* parameters belong in a plant; not {bad}')
    return check_overrides(f'plant {name}', emulator_schema(), data)
