"""Table 2 of the paper (paper units) and its one conversion to SI.

The paper states its simulation model in mm, mN and counts. This module is the only place
where those numbers are converted; everything downstream of it is SI (REP-103).
"""
from __future__ import annotations

import os
from typing import Mapping

import yaml

from xytable_hw_sim.rig_params import AxisParams

MM = 1e-3   # [m/mm]
MN = 1e-3   # [N/mN]

TABLE2_KEYS = (
    'theta_kg', 'a_c_pos_mN', 'a_c_neg_mN', 'a_v_pos_mNs_per_mm', 'a_v_neg_mNs_per_mm',
    'b_p_pos_mN', 'b_p_neg_mN', 'omega_p_rad_per_mm', 'phi_pos_over_omega_mm',
    'phi_neg_over_omega_mm', 'a_n_mN', 'K_counts_per_mN', 'off_mm', 'fac_mm_per_count',
)


def default_table2_path() -> str:
    """Return the path of the packaged table2.yaml (source tree or installed share/)."""
    here = os.path.dirname(os.path.abspath(__file__))
    candidates = [os.path.join(here, '..', 'config', 'table2.yaml')]
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(os.path.join(get_package_share_directory('xytable_hw_sim'),
                                       'config', 'table2.yaml'))
    except Exception:  # noqa: BLE001 - ament index absent: only the source-tree copy is tried
        pass
    for path in candidates:
        if os.path.isfile(path):
            return os.path.normpath(path)
    raise FileNotFoundError(
        'table2.yaml not found next to the xytable_hw_sim sources nor in its share directory; '
        'rebuild the workspace (./xytable --help bootstraps it)')


def load_table2(path: str | None = None) -> dict[str, dict[str, float]]:
    """Load Table 2 (paper units) as {'x': {...}, 'y': {...}}, checking every key is present."""
    path = path or default_table2_path()
    with open(path, encoding='utf-8') as fh:
        data = yaml.safe_load(fh)
    if not isinstance(data, dict) or set(data) != {'x', 'y'}:
        raise ValueError(f'{path}: expected exactly the mappings "x" and "y"')
    for axis in ('x', 'y'):
        missing = [k for k in TABLE2_KEYS if k not in data[axis]]
        if missing:
            raise ValueError(f'{path}: axis {axis} lacks {", ".join(missing)}')
    return {a: {k: float(v) for k, v in data[a].items()} for a in ('x', 'y')}


def axis_params_from_table2(row: Mapping[str, float]) -> AxisParams:
    """Convert one axis of Table 2 (paper units) to SI :class:`AxisParams`.

    mN -> N, mm -> m, mN s/mm -> N s/m (factor 1), rad/mm -> rad/m,
    phi/omega [mm] -> phi [rad] = omega_p [rad/mm] * (phi/omega) [mm],
    K [counts/mN] -> [counts/N], fac [mm/count] -> [m/count].
    """
    omega_rad_per_mm = row['omega_p_rad_per_mm']
    return AxisParams(
        mass_kg=row['theta_kg'],
        coulomb_pos_n=row['a_c_pos_mN'] * MN,
        coulomb_neg_n=row['a_c_neg_mN'] * MN,
        viscous_pos_nspm=row['a_v_pos_mNs_per_mm'] * MN / MM,
        viscous_neg_nspm=row['a_v_neg_mNs_per_mm'] * MN / MM,
        periodic_pos_n=row['b_p_pos_mN'] * MN,
        periodic_neg_n=row['b_p_neg_mN'] * MN,
        periodic_freq_radpm=omega_rad_per_mm / MM,
        periodic_phase_pos_rad=omega_rad_per_mm * row['phi_pos_over_omega_mm'],
        periodic_phase_neg_rad=omega_rad_per_mm * row['phi_neg_over_omega_mm'],
        ripple_n=row['a_n_mN'] * MN,
        da_gain_counts_per_n=row['K_counts_per_mN'] / MN,
        encoder_offset_m=row['off_mm'] * MM,
        encoder_scale_m_per_count=row['fac_mm_per_count'] * MM,
    )


def table2_axes(path: str | None = None) -> tuple[AxisParams, AxisParams]:
    """Return the (x, y) AxisParams of Table 2 in SI."""
    t = load_table2(path)
    return axis_params_from_table2(t['x']), axis_params_from_table2(t['y'])

