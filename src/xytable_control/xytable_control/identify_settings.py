"""Parameter specification of the identification node and its mapping to the experiment's
configuration. Pure (no ROS), like :mod:`settings`."""
from __future__ import annotations

from typing import Any, Mapping

from xytable_contract.codes import IDENTIFY_NODE
from xytable_contract.params import FROM_YAML, Param, SAMPLE_RATE, sample_period_s

from xytable_control.identification_config import AXES, AxisExperiment, ExperimentConfig
from xytable_control.param_files import load_param_file, package_config
from xytable_control.settings import axis_params, CALIBRATION_PARAMS, calibration_from_params

AXIS_CHOICES = ('x', 'y', 'both')

IDENTIFY_CORE_PARAMS: list[Param] = [
    SAMPLE_RATE,
    Param('axes', FROM_YAML, 'which axes to identify: x | y | both', choices=AXIS_CHOICES),
    Param('clock_mode', FROM_YAML, 'lockstep | realtime', choices=('lockstep', 'realtime')),
    Param('hold_s', FROM_YAML, 'rest between strokes [s]', 0.05, 60.0),
    Param('da_min', FROM_YAML, 'lowest DA code [counts]', -32768, -1),
    Param('da_max', FROM_YAML, 'highest DA code [counts]', 1, 32767),
] + CALIBRATION_PARAMS + axis_params('experiment', [
    ('window_m', '[lo, hi] of the strokes [m]', -10.0, 10.0),
    ('velocity_levels_mps', 'cruise speeds [m/s]', 1e-3, 10.0),
    ('accel_mps2', 'stroke acceleration [m/s^2]', 1e-3, 100.0),
    ('repeats', 'strokes per speed and direction', 1, 100),
    ('force_levels_n', 'constant-DA stroke forces [N]', 1e-3, 1e5),
    ('force_slot_s', 'length of a constant-DA stroke [s]', 1.5, 60.0),
    ('kp_npm', 'position loop P [N/m]', 1e-3, 1e8),
    ('kd_nspm', 'position loop D [N s/m]', 0.0, 1e6),
])


def identify_schema() -> list[Param]:
    """Every parameter of the identification node."""
    from xytable_control.schemas import schema_of
    return schema_of(IDENTIFY_CORE_PARAMS, default_identify_params()) + [
        Param('frame_id', 'xytable', 'frame_id of published headers')]


def default_identify_params() -> dict[str, Any]:
    """Defaults of the identification node (its packaged identify.yaml)."""
    return load_param_file(package_config('identify.yaml'), IDENTIFY_NODE)


def _floats(p, key, n=None) -> tuple[float, ...]:
    v = p[key]
    values = tuple(float(x) for x in (v if isinstance(v, (list, tuple)) else [v]))
    if n is not None and len(values) != n:
        raise ValueError(f'{key} = {list(values)} needs {n} values')
    return values


def experiment_from_params(p: Mapping[str, Any]) -> ExperimentConfig:
    """Dotted parameters -> validated ExperimentConfig (raises ValueError naming the culprit)."""
    cal = calibration_from_params(p)
    axes = []
    for a in AXES:
        e = f'experiment.{a}.'
        axes.append(AxisExperiment(
            window_m=_floats(p, e + 'window_m', 2),
            velocity_levels_mps=_floats(p, e + 'velocity_levels_mps'),
            accel_mps2=float(p[e + 'accel_mps2']),
            force_levels_n=_floats(p, e + 'force_levels_n'),
            kp_npm=float(p[e + 'kp_npm']), kd_nspm=float(p[e + 'kd_nspm']),
            repeats=int(p[e + 'repeats']), force_slot_s=float(p[e + 'force_slot_s'])))
    which = str(p['axes'])
    if which not in AXIS_CHOICES:
        raise ValueError(f'axes = {which!r}; allowed: {" | ".join(AXIS_CHOICES)}')
    cfg = ExperimentConfig(sample_period_s(p['sample_rate_hz']), cal, tuple(axes),
                           AXES if which == 'both' else (which,), float(p['hold_s']),
                           int(p['da_min']), int(p['da_max']))
    cfg.validate()
    return cfg


# ---------------------------------------------------------------- the FRF experiment
FRF_CORE_PARAMS: list[Param] = [
    SAMPLE_RATE,
    Param('axes', FROM_YAML, 'which axes to measure: x | y | both', choices=AXIS_CHOICES),
    Param('clock_mode', FROM_YAML, 'lockstep | realtime', choices=('lockstep', 'realtime')),
    Param('hold_s', FROM_YAML, 'rest between strokes [s]', 0.05, 60.0),
    Param('period_s', FROM_YAML, 'period of the multisine [s]', 0.1, 60.0),
    Param('f_min_hz', FROM_YAML, 'lowest line of the multisine [Hz]', 0.01, 1000.0),
    Param('f_max_hz', FROM_YAML, 'highest line of the multisine [Hz]', 0.01, 1000.0),
    Param('line_spacing_hz', FROM_YAML, 'spacing of the multisine lines, a multiple of 1 / '
          'period_s [Hz]', 0.01, 100.0),
    Param('flat_below_hz', FROM_YAML, 'the multisine lines below have the amplitude of this one '
          '[Hz]', 0.0, 1000.0),
    Param('settle_s', FROM_YAML, 'the start of each cruise the analysis leaves out [s]', 0.0, 60.0),
    Param('da_min', FROM_YAML, 'lowest DA code [counts]', -32768, -1),
    Param('da_max', FROM_YAML, 'highest DA code [counts]', 1, 32767),
] + CALIBRATION_PARAMS + axis_params('experiment', [
    ('window_m', '[lo, hi] of the strokes [m]', -10.0, 10.0),
    ('velocity_mps', 'cruise speed of the strokes [m/s]', 1e-3, 10.0),
    ('accel_mps2', 'stroke acceleration [m/s^2]', 1e-3, 100.0),
    ('excitation_rms_n', 'RMS of the multisine force [N]', 1e-3, 1e5),
    ('strokes', 'constant-velocity strokes', 1, 1000),
    ('kp_npm', 'position loop P [N/m]', 1e-3, 1e8),
    ('kd_nspm', 'position loop D [N s/m]', 0.0, 1e6),
])


def frf_schema() -> list[Param]:
    """Every parameter of the FRF experiment's node."""
    from xytable_control.schemas import schema_of
    return schema_of(FRF_CORE_PARAMS, default_frf_params()) + [
        Param('frame_id', 'xytable', 'frame_id of published headers')]


def default_frf_params() -> dict[str, Any]:
    """Defaults of the FRF experiment (its packaged frf.yaml)."""
    from xytable_contract.codes import FRF_NODE
    return load_param_file(package_config('frf.yaml'), FRF_NODE)


def frf_from_params(p: Mapping[str, Any]):
    """Dotted parameters -> validated FrfConfig (ValueError naming the culprit)."""
    from xytable_control.frf_experiment import FrfAxis, FrfConfig
    axes = []
    for a in AXES:
        e = f'experiment.{a}.'
        axes.append(FrfAxis(window_m=_floats(p, e + 'window_m', 2),
                            velocity_mps=float(p[e + 'velocity_mps']),
                            accel_mps2=float(p[e + 'accel_mps2']),
                            excitation_rms_n=float(p[e + 'excitation_rms_n']),
                            strokes=int(p[e + 'strokes']), kp_npm=float(p[e + 'kp_npm']),
                            kd_nspm=float(p[e + 'kd_nspm'])))
    which = str(p['axes'])
    if which not in AXIS_CHOICES:
        raise ValueError(f'axes = {which!r}; allowed: {" | ".join(AXIS_CHOICES)}')
    cfg = FrfConfig(sample_period_s(p['sample_rate_hz']), calibration_from_params(p), tuple(axes),
                    AXES if which == 'both' else (which,), float(p['period_s']),
                    float(p['f_min_hz']), float(p['f_max_hz']), float(p['line_spacing_hz']),
                    float(p['flat_below_hz']), float(p['settle_s']), float(p['hold_s']),
                    int(p['da_min']), int(p['da_max']))
    cfg.validate()
    return cfg
