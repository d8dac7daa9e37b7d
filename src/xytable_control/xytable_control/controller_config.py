"""The controller core's configuration (pure: no ROS): the modes, the Kalman and friction
switch options, the rig's calibration as the controller knows it, and
:class:`ControllerConfig` with its validation (a message naming the setting and its range)."""
from __future__ import annotations

from dataclasses import dataclass
import math

from xytable_contract.codes import SAMPLE_RATE_MAX_HZ, SAMPLE_RATE_MIN_HZ

from xytable_control.friction_model import AxisNominal, MODEL_CLASSES, N_PARAMS

MODES = ('pd', 'fixed', 'adaptive')
KALMAN_MASS_SOURCES = ('nominal', 'adapted')
# What the Kalman prediction takes as the force over [t_k, t_(k+1)): the commanded force, or
# the commanded force less the controller's model friction over the same interval (the net
# force that accelerates the table as far as the model knows). With "commanded" the filter
# meets every switch of the Coulomb compensation as a step disturbance it must learn again
# (docs/adaptation/floor.md: half the fixed-nominal floor's error).
KALMAN_INPUTS = ('commanded', 'net')
# Which direction the friction model takes for the interval the command is applied over:
# the sign of the estimated velocity at t_(k+1), or of the reference velocity in the middle
# of [t_(k+1), t_(k+2)) (known exactly, without the estimate's lag at a reversal).
FRICTION_SWITCHES = ('estimate', 'reference')
# With kalman.mass_source = adapted the prediction uses the adapted inertia, kept within this
# band around the nominal mass (an estimate that starts at 0 % must not divide by zero).
ADAPTED_MASS_BAND = (0.25, 4.0)
MODE_CODES = {'pd': 0, 'fixed': 1, 'adaptive': 2}
# The adaptation gain: diagonal (the convergence-time rule, one gain per parameter) or
# covariance (the same rule with the running regressor covariance: adaptation.py).
ADAPTATION_GAINS = ('diagonal', 'covariance')


@dataclass(frozen=True)
class AxisCalibration:
    """What the controller knows of the rig's scaling (data sheet values, SI)."""

    encoder_offset_m: float            # position at 0 counts [m]
    encoder_scale_m_per_count: float   # [m/count]
    da_gain_counts_per_n: float        # amplifier gain [DA counts/N]


@dataclass(frozen=True)
class ControllerConfig:
    """Everything the controller core needs; built once and validated by the node."""

    sample_period_s: float
    nominal: tuple[AxisNominal, AxisNominal]
    calibration: tuple[AxisCalibration, AxisCalibration]
    da_min: int = -2048
    da_max: int = 2047
    omega_c_rad_s: float = 4.0 * 2.0 * math.pi       # Table 1
    beta_c: float = 0.7                             # Table 1
    friction_model: str = 'full'
    direction_dependent: bool = True
    mode: str = 'adaptive'
    initial_fraction: float = 0.0
    initial_parameters: tuple[float, ...] | None = None   # 18 values, overrides the fraction
    convergence_time_s: float = 1.0
    detune: float = 1.0
    design_velocity_rms_mps: float = 0.2 * 4.0 * math.pi / 3.5 / math.sqrt(2.0)
    design_accel_rms_mps2: float = 0.2 * (4.0 * math.pi / 3.5) ** 2 / math.sqrt(2.0)
    gains: tuple[float, ...] | None = None          # 18 values, overrides the rule
    adaptation_gain: str = 'diagonal'               # diagonal | covariance (adaptation.py)
    covariance_memory_s: float = 3.5                # covariance gain: memory of R [s]
    freeze_on_saturation: bool = False
    projection: bool = False
    projection_factor: float = 3.0                  # |theta_i| <= factor * |nominal_i| (+ margin)
    dead_zone_mps: float = 0.0
    leakage_per_s: float = 0.0
    kalman_model: str = 'ca'
    kalman_process_noise: float = 200.0             # ca: jerk [m/s^3]; cv: acceleration [m/s^2]
    kalman_mass_kg: tuple[float, float] | None = None   # default: nominal masses
    kalman_mass_source: str = 'nominal'             # nominal | adapted (theta_1, theta_2)
    kalman_input: str = 'commanded'                 # commanded | net (less the model friction)
    friction_switch: str = 'estimate'               # estimate | reference: the sign of g(.)

    def validate(self) -> None:
        """Raise ValueError naming the first invalid setting and its allowed range."""
        if not 1.0 / SAMPLE_RATE_MAX_HZ - 1e-12 <= self.sample_period_s <= 1.0 / SAMPLE_RATE_MIN_HZ + 1e-12:
            _bad('sample_period_s', self.sample_period_s,
                 f'[{1.0 / SAMPLE_RATE_MAX_HZ:g}, {1.0 / SAMPLE_RATE_MIN_HZ:g}] s '
                 f'({SAMPLE_RATE_MIN_HZ:g} .. {SAMPLE_RATE_MAX_HZ:g} Hz)')
        for name, value, choices in (
                ('friction_model', self.friction_model, MODEL_CLASSES), ('mode', self.mode, MODES),
                ('kalman.model', self.kalman_model, ('ca', 'cv')),
                ('kalman.mass_source', self.kalman_mass_source, KALMAN_MASS_SOURCES),
                ('kalman.input', self.kalman_input, KALMAN_INPUTS),
                ('friction_switch', self.friction_switch, FRICTION_SWITCHES),
                ('adaptation.gain', self.adaptation_gain, ADAPTATION_GAINS)):
            if value not in choices:
                _bad(name, value, ' | '.join(choices))
        for name, v, lo, hi in (('omega_c_rad_s', self.omega_c_rad_s, 0.1, 1000.0),
                                ('beta_c', self.beta_c, 0.05, 5.0),
                                ('initial_fraction', self.initial_fraction, 0.0, 2.0),
                                ('convergence_time_s', self.convergence_time_s, 0.01, 1e4),
                                ('detune', self.detune, 1e-3, 1e6),
                                ('projection_factor', self.projection_factor, 1.0, 100.0),
                                ('dead_zone_mps', self.dead_zone_mps, 0.0, 1.0),
                                ('leakage_per_s', self.leakage_per_s, 0.0, 100.0),
                                ('adaptation.covariance_memory_s', self.covariance_memory_s,
                                 10.0 * self.sample_period_s, 1e4),
                                ('kalman.process_noise', self.kalman_process_noise, 1e-6, 1e7)):
            if not (lo <= v <= hi and math.isfinite(v)):
                _bad(name, v, f'[{lo}, {hi}]')
        self._validate_model()

    def _validate_model(self) -> None:
        """The nominal model, the calibration, the converter and the vectors."""
        for axis, nom in zip('xy', self.nominal):
            if not nom.mass_kg > 0.0:
                _bad(f'nominal.{axis}.mass_kg', nom.mass_kg, '> 0 kg')
            for f in ('coulomb_pos_n', 'coulomb_neg_n', 'viscous_pos_nspm', 'viscous_neg_nspm',
                      'periodic_pos_n', 'periodic_neg_n', 'periodic_freq_radpm'):
                if not getattr(nom, f) >= 0.0:
                    _bad(f'nominal.{axis}.{f}', getattr(nom, f), '>= 0')
        for axis, cal in zip('xy', self.calibration):
            if not cal.encoder_scale_m_per_count > 0.0:
                _bad(f'calibration.{axis}.encoder_scale_m_per_count',
                     cal.encoder_scale_m_per_count, '> 0 m/count')
            if not cal.da_gain_counts_per_n > 0.0:
                _bad(f'calibration.{axis}.da_gain_counts_per_n', cal.da_gain_counts_per_n,
                     '> 0 counts/N')
        if not self.da_min < 0 < self.da_max:
            _bad('da_min/da_max', (self.da_min, self.da_max), 'da_min < 0 < da_max')
        for name, vec in (('initial_parameters', self.initial_parameters), ('gains', self.gains)):
            if vec is not None and (len(vec) != N_PARAMS or not all(math.isfinite(v) for v in vec)):
                _bad(name, vec, f'{N_PARAMS} finite values')
        if self.gains is not None and any(g < 0 for g in self.gains):
            _bad('gains', self.gains, 'all >= 0')
        if self.gains is not None and self.adaptation_gain == 'covariance':
            _bad('adaptation.gain', self.adaptation_gain,
                 'diagonal with explicit adaptation.gains (the covariance gain is the rule\'s)')

    @property
    def lambda_per_s(self) -> float:
        """Lambda = omega_c / (2 beta_c) [1/s], from Lambda K_v = omega_c^2 M, K_v = 2 beta_c omega_c M."""
        return self.omega_c_rad_s / (2.0 * self.beta_c)

    def kv(self, axis: int) -> float:
        """K_v = 2 beta_c omega_c M of an axis [N s/m]."""
        return 2.0 * self.beta_c * self.omega_c_rad_s * self.nominal[axis].mass_kg


def _bad(name, value, allowed):
    raise ValueError(f'controller parameter {name} = {value!r} is out of range; '
                     f'allowed: {allowed}')
