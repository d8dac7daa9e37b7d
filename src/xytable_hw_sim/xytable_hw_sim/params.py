"""The emulator's typed parameter schema (pure: no rclpy).

The hardware contract's parameters (:data:`xytable_contract.params.HARDWARE_PARAMS`, shared
with the driver), the emulator's own, and the true plant parameters ``plant.<axis>.<field>``,
whose defaults are Table 2 (converted once, in :mod:`xytable_hw_sim.table2`) or the
``table2_file`` given. The node declares them from here, ``./xytable run`` checks ``--set
hw_sim.*`` against them and :func:`validate` does the checks that span several parameters,
for both.
"""
from __future__ import annotations

from typing import Any, Mapping

from xytable_contract.params import HARDWARE_PARAMS, Param, sample_period_s

from xytable_hw_sim.plant import WORKING_AREA_M
from xytable_hw_sim.rig_params import AxisParams, RigParams
from xytable_hw_sim.rig_effects import AxisEffects, EFFECT_FIELDS
from xytable_hw_sim.table2 import table2_axes

ENGINES = ('compiled', 'python')


def numba_available() -> bool:
    """Whether numba can be imported here (the compiled engine needs it)."""
    import importlib.util
    return importlib.util.find_spec('numba') is not None


AXIS_FIELDS = list(AxisParams.__dataclass_fields__)
AXIS_UNITS = {
    'mass_kg': 'inertia theta [kg]', 'coulomb_pos_n': 'Coulomb friction a_c+ [N]',
    'coulomb_neg_n': 'Coulomb friction a_c- [N]', 'viscous_pos_nspm': 'viscous a_v+ [N s/m]',
    'viscous_neg_nspm': 'viscous a_v- [N s/m]', 'periodic_pos_n': 'periodic amplitude b_p+ [N]',
    'periodic_neg_n': 'periodic amplitude b_p- [N]',
    'periodic_freq_radpm': 'periodic spatial frequency w_p [rad/m]',
    'periodic_phase_pos_rad': 'periodic phase phi_p+ [rad]',
    'periodic_phase_neg_rad': 'periodic phase phi_p- [rad]',
    'ripple_n': 'torque-ripple amplitude a_n [N]',
    'da_gain_counts_per_n': 'amplifier gain K [DA counts/N]',
    'encoder_offset_m': 'encoder offset off [m]',
    'encoder_scale_m_per_count': 'encoder scale fac [m/count]',
}

# The table at rest where a run starts unless told otherwise: the start of the packaged
# trajectory's run-in (xytable_control.trajectory.start_position of trajectory.yaml; the
# emulator cannot import the controller's package, so tests/test_nominal_model.py checks it).
REST_POSITION_M = (0.8445041867912629, 0.6050144175636353)
# The emulator's own parameters (the driver accepts the first four and ignores them).
EMULATOR_PARAMS: list[Param] = [
    Param('seed', 1, 'torque-ripple seed', 0, 2**31 - 1),
    Param('ripple_enabled', True, 'torque ripple 2 a_n (rand - 0.5) on/off'),
    Param('initial_position_m', list(REST_POSITION_M), 'initial [x, y] position at rest [m]',
          -0.5, 2.5),
    Param('travel_limits_m', list(WORKING_AREA_M), 'end stops [x_min, x_max, y_min, y_max] of '
          'the table [m]: an axis that reaches one stops on it and the amplifiers trip',
          -1.0, 3.0),
    Param('finish_linger_s', 0.5, 'after the last sample, stay this long (wall) so that it '
          'reaches every subscriber [s]', 0.0, 60.0),
    Param('da_min', -2048, 'lowest DA code [counts]', -32768, -1),
    Param('da_max', 2047, 'highest DA code [counts]', 1, 32767),
    Param('table2_file', '', 'Table 2 YAML in paper units ("" = packaged)'),
    Param('start_paused', False, 'lockstep: hold the sample clock at sample 0 until ~/step or '
          '~/resume'),
    Param('pause_at_sample', -1, 'lockstep: hold the sample clock once sample N is out, as '
          '~/pause would then, until ~/step or ~/resume (-1: never): a run stopped, inspected '
          'or faulted at a sample number, whatever the host\'s speed', -1, 2**31 - 1),
    Param('engine', 'compiled' if numba_available() else 'python', "the plant's sample step "
          'and its encoder and truth messages: compiled (numba kernels, bit-identical to '
          "python; the default where numba is present; the Appendix plant: with a rig effect "
          'on, the plant steps in Python either way) | python (the reference)', choices=ENGINES),
]

# Fault injection: what the safety limits exist for (off by default).
FAULT_PARAMS: list[Param] = [
    Param('fault.obstacle_axis', '', 'an obstacle blocks this axis ("" none | x | y): the '
          'carriage stops on it, the amplifiers stay on (no limit switch)',
          choices=('', 'x', 'y')),
    Param('fault.obstacle_position_m', 1.0, 'where the obstacle is on that axis [m]; the '
          'carriage cannot pass it from the side it is on when the obstacle appears', -1.0, 3.0),
    Param('fault.obstacle_from_s', 0.0, 'the obstacle appears this long after sampling starts '
          '(sample clock) [s]', 0.0, 1e6),
]


# The real rig's effects (rig_dynamics), per axis and for the DA transport delay; all off by
# default (the Appendix plant). ./xytable run --plant rig sets them (config/plants/rig.yaml).
_EFFECT_TEXT = {
    'resonance_hz': ('first resonance of the transmission, motor side against the carriage '
                     '[Hz] (0: rigid, the Appendix)', 0.0, 2000.0, None),
    'resonance_damping': ('damping ratio of that resonance [-]', 0.0, 2.0, None),
    'motor_mass_fraction': ('share of the inertia on the motor side [-]', 0.02, 0.98, None),
    'encoder_side': ('where the encoder is: motor (the rig) | carriage', None, None,
                     ('motor', 'carriage')),
    'carriage_friction_share': ('share of the Coulomb and viscous friction at the carriage\'s '
                                'slides [-] (the rest, and the periodic friction, at the motor)',
                                0.0, 1.0, None),
    'backlash_m': ('dead band of the transmission [m]', 0.0, 0.01, None),
    'current_loop_hz': ('current-loop bandwidth (-3 dB) of the amplifier [Hz] (0: ideal)', 0.0,
                        1e5, None),
    'current_loop_order': ('order of the current loop: 1 | 2', 1, 2, None),
    'current_loop_damping': ('second-order current loop: damping ratio [-]', 0.05, 5.0, None),
    'stribeck_ratio': ('breakaway force over the Coulomb force (Stribeck) [-] (1: none)', 1.0,
                       5.0, None),
    'stribeck_velocity_mps': ('Stribeck velocity [m/s]', 1e-5, 1.0, None),
    'coulomb_drift': ('bound of the Coulomb friction\'s relative drift during a run [-] (0: '
                      'none)', 0.0, 0.9, None),
    'coulomb_drift_rate_per_s': ('RMS rate of that drift [1/sqrt(s)]', 0.0, 10.0, None),
}


def rig_params() -> list[Param]:
    """``rig.<axis>.<effect>`` and ``rig.delay_samples``, defaults off."""
    defaults = AxisEffects()
    out = [Param('rig.delay_samples', 0, 'DA codes applied this many samples late (transport '
                 'and computation delay of the amplifier chain) [samples]', 0, 50)]
    for axis in ('x', 'y'):
        for name in EFFECT_FIELDS:
            text, low, high, choices = _EFFECT_TEXT[name]
            out.append(Param(f'rig.{axis}.{name}', getattr(defaults, name), f'{axis}: {text}',
                             low, high, choices))
    return out


def plant_params(table2_file: str | None = None) -> list[Param]:
    """``plant.<axis>.<field>``, defaults from Table 2 (packaged, or the file given)."""
    return [Param(f'plant.{axis}.{f}', float(getattr(base, f)), f'{axis}: {AXIS_UNITS[f]}')
            for axis, base in zip(('x', 'y'), table2_axes(table2_file or None)) for f in AXIS_FIELDS]


def emulator_schema(table2_file: str | None = None) -> list[Param]:
    """Every parameter of the emulator node."""
    return [*HARDWARE_PARAMS, *EMULATOR_PARAMS, *FAULT_PARAMS, *rig_params(),
            *plant_params(table2_file)]


def validate(p: Mapping[str, Any]) -> tuple[RigParams, tuple[float, float], tuple[float, ...]]:
    """The checks across parameters (list lengths, ordered limits, the physical ranges of the
    plant): (rig, initial position, travel limits), or ValueError naming the parameter."""
    init = tuple(float(v) for v in p['initial_position_m'])
    if len(init) != 2:
        raise ValueError(f'parameter initial_position_m = {list(init)!r} needs exactly 2 values [m]')
    travel = tuple(float(v) for v in p['travel_limits_m'])
    if len(travel) != 4 or not (travel[0] < travel[1] and travel[2] < travel[3]):
        raise ValueError(f'parameter travel_limits_m = {list(travel)!r} needs 4 values '
                         '[x_min, x_max, y_min, y_max] with min < max [m]')
    axes = [AxisParams(**{f: float(p[f'plant.{a}.{f}']) for f in AXIS_FIELDS}) for a in ('x', 'y')]
    defaults = AxisEffects()
    effects = tuple(AxisEffects(**{f: p.get(f'rig.{a}.{f}', getattr(defaults, f))
                                   for f in EFFECT_FIELDS}) for a in ('x', 'y'))
    rig = RigParams(axes[0], axes[1], sample_period_s(p['sample_rate_hz']), int(p['da_min']),
                    int(p['da_max']), bool(p['ripple_enabled']), effects,
                    int(p.get('rig.delay_samples', 0)))
    rig.validate()
    if p.get('engine') == 'compiled' and not numba_available():
        raise ValueError('parameter engine = compiled needs numba, which is not installed '
                         'here; set engine: python (the reference, bit-identical and slower)')
    return rig, init, travel


def obstacle(p: Mapping[str, Any]) -> tuple[int, float, float] | None:
    """(axis index, position [m], from [s]) of the fault.obstacle_* parameters, or None."""
    axis = p.get('fault.obstacle_axis', '')
    if not axis:
        return None
    return 'xy'.index(axis), float(p['fault.obstacle_position_m']), float(p['fault.obstacle_from_s'])


def packaged_defaults() -> dict[str, Any]:
    """The schema's defaults with the packaged config/hw_sim.yaml over them, as the file says
    them: what a run's hardware parameters start from."""
    import os
    from ament_index_python.packages import get_package_share_directory
    from xytable_contract.params import defaults
    path = os.path.join(get_package_share_directory('xytable_hw_sim'), 'config', 'hw_sim.yaml')
    params = defaults(emulator_schema())
    params.update(_file_section(path, 'xytable_hw_sim'))
    return params


def load_parameter_file(path: str, node: str = 'xytable_hw_sim') -> dict[str, Any]:
    """The emulator's parameters from a ROS 2 parameter file (its ``node: ros__parameters:``
    section, nested keys as dotted names) over the schema's defaults, checked against the
    schema; ValueError naming the file and the parameter."""
    from xytable_contract.params import check_overrides, defaults
    flat = _file_section(path, node)
    schema = emulator_schema(flat.get('table2_file') or None)
    known = {p.name for p in schema}
    p = defaults(schema)
    p.update(check_overrides(node, schema, {k: v for k, v in flat.items() if k in known}))
    return p


def _file_section(path: str, node: str) -> dict[str, Any]:
    """A parameter file's ``node: ros__parameters:`` section, nested keys as dotted names."""
    import yaml
    try:
        with open(path, encoding='utf-8') as fh:
            data = yaml.safe_load(fh) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f'parameter file {path}: {exc}') from None
    section = (data.get(node) or {}).get('ros__parameters') if isinstance(data, dict) else None
    if not isinstance(section, dict):
        raise ValueError(f'parameter file {path} has no "{node}: ros__parameters:" section')
    flat: dict[str, Any] = {}

    def walk(prefix: str, value: Any) -> None:
        if isinstance(value, dict):
            for k, v in value.items():
                walk(f'{prefix}{k}.', v)
        else:
            flat[prefix[:-1]] = value
    walk('', section)
    return flat
