"""Parameter specifications of the controller and trajectory nodes and their mapping to the
core configurations. Pure (no ROS): the nodes declare these parameters, the headless loop and
the tests build the same configurations from the same YAML files.

A parameter file is the usual ROS 2 layout ``<node>: {ros__parameters: {...}}``; nested keys
become dotted names (``nominal.x.mass_kg``).
"""
from __future__ import annotations

from dataclasses import replace
import math
from typing import Any, Mapping

from xytable_contract.params import FROM_YAML, Param, SAMPLE_RATE, sample_period_s

from xytable_control.controller_config import (ADAPTATION_GAINS, AxisCalibration,
                                               ControllerConfig, FRICTION_SWITCHES,
                                               KALMAN_INPUTS, KALMAN_MASS_SOURCES, MODES)
from xytable_control.friction_model import AxisNominal, MODEL_CLASSES, N_PARAMS
from xytable_control.param_files import load_param_file, load_parameter_vector, package_config
from xytable_control.trajectory import TrajectoryParams

CONTROLLER_NODE = 'xytable_controller'
TRAJECTORY_NODE = 'xytable_trajectory'


def axis_params(prefix: str, fields: list[tuple[str, str, float, float]]) -> list[Param]:
    """``prefix.x.<field>`` and ``prefix.y.<field>`` for each (field, description, low, high),
    their defaults from the packaged YAML."""
    return [Param(f'{prefix}.{a}.{f}', FROM_YAML, f'{a}: {d}', lo, hi)
            for a in ('x', 'y') for f, d, lo, hi in fields]


# The rig's data-sheet scaling, declared alike by every node that converts counts (the
# controller, the identification node).
CALIBRATION_PARAMS: list[Param] = axis_params('calibration', [
    ('encoder_offset_m', 'position at 0 counts [m]', -10.0, 10.0),
    ('encoder_scale_m_per_count', 'encoder scale [m/count]', 1e-9, 1e-2),
    ('da_gain_counts_per_n', 'amplifier gain [DA counts/N]', 1e-3, 1e4),
])

CONTROLLER_CORE_PARAMS: list[Param] = [
    SAMPLE_RATE,
    Param('mode', FROM_YAML, 'pd | fixed | adaptive', choices=MODES),
    Param('friction_model', FROM_YAML, 'friction model class', choices=MODEL_CLASSES),
    Param('direction_dependent', FROM_YAML, 'separate + and - friction parameters'),
    Param('initial_fraction', FROM_YAML, 'initial estimate as a fraction of the nominal model [-]',
          0.0, 2.0),
    Param('initial_parameters_file', FROM_YAML, 'YAML with 18 initial parameters ("" = none)'),
    Param('save_parameters_file', FROM_YAML, 'write the adapted parameters here at shutdown ("" = '
          'none)'),
    Param('omega_c_rad_s', FROM_YAML, 'error dynamics bandwidth omega_c [rad/s]',
          0.1, 1000.0, tunable=True),
    Param('beta_c', FROM_YAML, 'error dynamics damping beta_c [-]', 0.05, 5.0, tunable=True),
    Param('da_min', FROM_YAML, 'lowest DA code [counts]', -32768, -1),
    Param('da_max', FROM_YAML, 'highest DA code [counts]', 1, 32767),
    Param('reference_wait_s', FROM_YAML, 'lockstep: wait for a missing reference (wall) [s]',
          0.0, 60.0),
    Param('clock_mode', FROM_YAML, 'lockstep (every sample in order, deep queue) | realtime (the '
          'newest encoder sample wins)', choices=('lockstep', 'realtime')),
    Param('max_bridged_samples', FROM_YAML, 'encoder samples that may be missing in a row and are '
          'bridged by the Kalman prediction; a longer gap holds zero output for that sample '
          '[samples]', 0, 1000),
    Param('adaptation.convergence_time_s', FROM_YAML, 'tuning rule convergence time T_a [s]',
          0.01, 1e4, tunable=True),
    Param('adaptation.detune', FROM_YAML, 'divides all adaptation gains [-]',
          1e-3, 1e6, tunable=True),
    Param('adaptation.design_velocity_rms_mps', FROM_YAML, 'RMS speed of the design task [m/s]',
          1e-4, 10.0),
    Param('adaptation.design_accel_rms_mps2', FROM_YAML, 'RMS acceleration of the design task '
          '[m/s^2]', 1e-4, 100.0),
    Param('adaptation.gains', FROM_YAML, '18 comma-separated Gamma^-1 entries ("" = tuning rule)'),
    Param('adaptation.gain', FROM_YAML, 'diagonal (the rule: one gain per parameter) | covariance '
          '(the rule with the running regressor covariance)', choices=ADAPTATION_GAINS),
    Param('adaptation.covariance_memory_s', FROM_YAML, 'covariance gain: memory of the regressor '
          'covariance [s]', 0.01, 1e4),
    Param('adaptation.freeze_on_saturation', FROM_YAML, 'no adaptation while the command '
          'saturates', tunable=True),
    Param('adaptation.projection', FROM_YAML, 'project estimates into '
          '+-projection_factor*|nominal|', tunable=True),
    Param('adaptation.projection_factor', FROM_YAML, 'projection bound factor [-]',
          1.0, 100.0, tunable=True),
    Param('adaptation.dead_zone_mps', FROM_YAML, 'adaptation dead zone on |s| [m/s]',
          0.0, 1.0, tunable=True),
    Param('adaptation.leakage_per_s', FROM_YAML, 'sigma-modification leakage [1/s]',
          0.0, 100.0, tunable=True),
    Param('kalman.model', FROM_YAML, 'ca | cv', choices=('ca', 'cv')),
    Param('kalman.process_noise', FROM_YAML, 'ca: jerk std [m/s^3]; cv: acceleration std [m/s^2]',
          1e-6, 1e7),
    Param('kalman.mass_source', FROM_YAML, 'inertia of the prediction: nominal | adapted (the '
          'adapted theta_1, theta_2, kept within 0.25..4 x nominal)', choices=KALMAN_MASS_SOURCES),
    Param('kalman.input', FROM_YAML, 'force the prediction takes: commanded | net (commanded less '
          'the model friction)', choices=KALMAN_INPUTS),
    Param('friction_switch', FROM_YAML, 'direction of the friction model: estimate (sign of the '
          'estimated velocity) | reference (sign of the reference velocity over the applied '
          'interval)', choices=FRICTION_SWITCHES),
    Param('safety.following_error_m', FROM_YAML, '[x, y] following-error trip |q_d - q| (0: off) '
          '[m]', 0.0, 1.0, tunable=True),
    Param('safety.travel_min_m', FROM_YAML, '[x, y] soft travel limit, lower: trip below it [m]',
          -1.0, 3.0, tunable=True),
    Param('safety.travel_max_m', FROM_YAML, '[x, y] soft travel limit, upper: trip above it [m]',
          -1.0, 3.0, tunable=True),
] + CALIBRATION_PARAMS + axis_params('nominal', [
    ('mass_kg', 'nominal inertia [kg]', 1e-3, 1e4),
    ('coulomb_pos_n', 'nominal a_c+ [N]', 0.0, 1e4),
    ('coulomb_neg_n', 'nominal a_c- [N]', 0.0, 1e4),
    ('viscous_pos_nspm', 'nominal a_v+ [N s/m]', 0.0, 1e5),
    ('viscous_neg_nspm', 'nominal a_v- [N s/m]', 0.0, 1e5),
    ('periodic_pos_n', 'nominal b_p+ [N]', 0.0, 1e4),
    ('periodic_neg_n', 'nominal b_p- [N]', 0.0, 1e4),
    ('periodic_phase_pos_rad', 'nominal phi_p+ [rad]', -1e4, 1e4),
    ('periodic_phase_neg_rad', 'nominal phi_p- [rad]', -1e4, 1e4),
    ('periodic_freq_radpm', 'spatial frequency w_p, known [rad/m]', 0.0, 1e5),
])

TRAJECTORY_CORE_PARAMS: list[Param] = [
    SAMPLE_RATE,
    Param('center_x_m', FROM_YAML, 'a [m]', 0.0, 2.0),
    Param('center_y_m', FROM_YAML, 'b [m]', 0.0, 2.0),
    Param('radius_m', FROM_YAML, 'R_d [m]', 1e-3, 0.5),
    Param('omega_rad_s', FROM_YAML, 'omega_d [rad/s]', 1e-3, 50.0),
    Param('psi0_rad', FROM_YAML, 'psi_0 [rad]', -2 * math.pi, 2 * math.pi),
    Param('cycle_s', FROM_YAML, 'cycle duration [s]', 0.01, 600.0),
    Param('cycles', FROM_YAML, 'number of cycles', 1, 1000),
    Param('run_in_s', FROM_YAML, 'run-in duration [s]', 0.05, 60.0),
    Param('start_hold_s', FROM_YAML, 'rest before the run-in [s]', 0.0, 60.0),
    Param('end_hold_s', FROM_YAML, 'rest after the run-out [s]', 0.0, 60.0),
    Param('chunk_samples', FROM_YAML, 'samples per ReferenceChunk', 1, 10000),
    Param('lookahead_s', FROM_YAML, 'published horizon ahead of the rig [s]', 0.05, 600.0),
]


def default_controller_params() -> dict[str, Any]:
    """Defaults of the controller node (its packaged controller.yaml)."""
    return load_param_file(package_config('controller.yaml'), CONTROLLER_NODE)


def default_trajectory_params() -> dict[str, Any]:
    """Defaults of the trajectory node (its packaged trajectory.yaml)."""
    return load_param_file(package_config('trajectory.yaml'), TRAJECTORY_NODE)


def _floats(text: str, name: str) -> tuple[float, ...] | None:
    text = (text or '').strip()
    if not text:
        return None
    try:
        values = tuple(float(v) for v in text.replace(';', ',').split(','))
    except ValueError:
        raise ValueError(f'{name} = {text!r}: expected {N_PARAMS} comma-separated numbers') from None
    if len(values) != N_PARAMS:
        raise ValueError(f'{name} has {len(values)} values; expected {N_PARAMS}')
    return values


def _per_axis(p: Mapping[str, Any], prefix: str, cls) -> tuple:
    """``<prefix>.<axis>.<field>`` -> (cls for x, cls for y)."""
    return tuple(cls(**{f: float(p[f'{prefix}.{a}.{f}']) for f in cls.__dataclass_fields__})
                 for a in ('x', 'y'))


def calibration_from_params(p: Mapping[str, Any]) -> tuple[AxisCalibration, AxisCalibration]:
    """``calibration.<axis>.<field>`` (CALIBRATION_PARAMS) -> the x and y AxisCalibration."""
    return _per_axis(p, 'calibration', AxisCalibration)


def controller_config_from_params(p: Mapping[str, Any]) -> ControllerConfig:
    """Dotted parameters -> validated ControllerConfig (raises ValueError naming the culprit)."""
    nominal = _per_axis(p, 'nominal', AxisNominal)
    calibration = calibration_from_params(p)
    init_file = str(p.get('initial_parameters_file', '') or '')
    cfg = ControllerConfig(
        sample_period_s=sample_period_s(p['sample_rate_hz']),
        nominal=nominal, calibration=calibration,
        da_min=int(p['da_min']), da_max=int(p['da_max']),
        omega_c_rad_s=float(p['omega_c_rad_s']), beta_c=float(p['beta_c']),
        friction_model=str(p['friction_model']), direction_dependent=bool(p['direction_dependent']),
        mode=str(p['mode']), initial_fraction=float(p['initial_fraction']),
        initial_parameters=load_parameter_vector(init_file) if init_file else None,
        convergence_time_s=float(p['adaptation.convergence_time_s']),
        detune=float(p['adaptation.detune']),
        design_velocity_rms_mps=float(p['adaptation.design_velocity_rms_mps']),
        design_accel_rms_mps2=float(p['adaptation.design_accel_rms_mps2']),
        gains=_floats(str(p.get('adaptation.gains', '')), 'adaptation.gains'),
        adaptation_gain=str(p.get('adaptation.gain', 'diagonal')),
        covariance_memory_s=float(p.get('adaptation.covariance_memory_s', 3.5)),
        freeze_on_saturation=bool(p['adaptation.freeze_on_saturation']),
        projection=bool(p['adaptation.projection']),
        projection_factor=float(p['adaptation.projection_factor']),
        dead_zone_mps=float(p['adaptation.dead_zone_mps']),
        leakage_per_s=float(p['adaptation.leakage_per_s']),
        kalman_model=str(p['kalman.model']),
        kalman_process_noise=float(p['kalman.process_noise']),
        kalman_mass_source=str(p.get('kalman.mass_source', 'nominal')),
        kalman_input=str(p.get('kalman.input', 'commanded')),
        friction_switch=str(p.get('friction_switch', 'estimate')),
    )
    cfg.validate()
    return cfg


# The tunable parameters of the controller (CONTROLLER_CORE_PARAMS, tunable=True) that are fields of
# ControllerConfig, and their fields; the other tunables are the safety limits (safety.*).
TUNABLE_CONFIG_FIELDS = {
    'omega_c_rad_s': 'omega_c_rad_s', 'beta_c': 'beta_c',
    'adaptation.convergence_time_s': 'convergence_time_s', 'adaptation.detune': 'detune',
    'adaptation.freeze_on_saturation': 'freeze_on_saturation',
    'adaptation.projection': 'projection', 'adaptation.projection_factor': 'projection_factor',
    'adaptation.dead_zone_mps': 'dead_zone_mps', 'adaptation.leakage_per_s': 'leakage_per_s',
}
SAFETY_PREFIX = 'safety.'


def retuned(cfg: ControllerConfig, safety, changes: Mapping[str, Any]):
    """(config, safety) with tunable parameter changes (dotted names) applied, validated as at
    start-up (ValueError naming the culprit); the arguments are not changed."""
    fields, limits = {}, {}
    for name, value in changes.items():
        if name in TUNABLE_CONFIG_FIELDS:
            fields[TUNABLE_CONFIG_FIELDS[name]] = value
        elif name.startswith(SAFETY_PREFIX):
            limits[name[len(SAFETY_PREFIX):]] = value
        else:
            raise ValueError(f'parameter {name!r} is fixed for a run (not tunable)')
    new_cfg = replace(cfg, **fields)
    new_cfg.validate()
    return new_cfg, (safety.retuned(**limits) if limits else safety)


def safety_from_params(p: Mapping[str, Any]):
    """Dotted parameters -> MotionSafety (raises ValueError naming the culprit)."""
    from xytable_control.safety import MotionSafety
    vals = {}
    for name in ('following_error_m', 'travel_min_m', 'travel_max_m'):
        v = [float(x) for x in p[f'safety.{name}']]
        if len(v) != 2:
            raise ValueError(f'safety.{name} = {v!r} needs 2 values [x, y] (m)')
        vals[name] = tuple(v)
    return MotionSafety(**vals)


def trajectory_params_from_params(p: Mapping[str, Any]) -> TrajectoryParams:
    """Dotted parameters -> validated TrajectoryParams."""
    tp = TrajectoryParams(
        center_x_m=float(p['center_x_m']), center_y_m=float(p['center_y_m']),
        radius_m=float(p['radius_m']), omega_rad_s=float(p['omega_rad_s']),
        psi0_rad=float(p['psi0_rad']), cycle_s=float(p['cycle_s']), cycles=int(p['cycles']),
        run_in_s=float(p['run_in_s']), start_hold_s=float(p['start_hold_s']),
        end_hold_s=float(p['end_hold_s']))
    tp.validate()
    return tp


def describe_controller(c: ControllerConfig, clock_mode: str) -> str:
    """One line saying how the controller runs (its start-up log)."""
    return (f'{c.mode} control, friction model {c.friction_model}'
            f'{" (direction dependent)" if c.direction_dependent else ""}, initial estimate '
            f'{"file" if c.initial_parameters else f"{c.initial_fraction:g} x nominal"}, '
            f'{1.0 / c.sample_period_s:g} Hz, {clock_mode} input')
