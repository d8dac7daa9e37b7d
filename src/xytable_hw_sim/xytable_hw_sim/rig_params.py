"""The emulated rig's true parameters (pure, SI): per axis (:class:`AxisParams`, Table 2
converted in ``table2.py``) and the whole rig (:class:`RigParams`), each with the check of its
physical ranges."""
from __future__ import annotations

from dataclasses import dataclass
import math

from xytable_contract.codes import SAMPLE_RATE_MAX_HZ, SAMPLE_RATE_MIN_HZ
from xytable_hw_sim.rig_effects import AxisEffects


@dataclass(frozen=True)
class AxisParams:
    """True parameters of one axis of the rig (SI units)."""

    mass_kg: float                    # inertia theta [kg]
    coulomb_pos_n: float              # a_c+ [N]
    coulomb_neg_n: float              # a_c- [N]
    viscous_pos_nspm: float           # a_v+ [N s/m]
    viscous_neg_nspm: float           # a_v- [N s/m]
    periodic_pos_n: float             # b_p+ [N]
    periodic_neg_n: float             # b_p- [N]
    periodic_freq_radpm: float        # w_p [rad/m]
    periodic_phase_pos_rad: float     # phi_p+ [rad]
    periodic_phase_neg_rad: float     # phi_p- [rad]
    ripple_n: float                   # torque-ripple amplitude a_n [N]
    da_gain_counts_per_n: float       # amplifier gain K [DA counts/N]
    encoder_offset_m: float           # off [m]
    encoder_scale_m_per_count: float  # fac [m/count]

    def validate(self, axis: str) -> None:
        """Raise ValueError naming the first parameter outside its physical range."""
        checks = [
            ('mass_kg', self.mass_kg > 0.0, '> 0'),
            ('coulomb_pos_n', self.coulomb_pos_n >= 0.0, '>= 0'),
            ('coulomb_neg_n', self.coulomb_neg_n >= 0.0, '>= 0'),
            ('viscous_pos_nspm', self.viscous_pos_nspm >= 0.0, '>= 0'),
            ('viscous_neg_nspm', self.viscous_neg_nspm >= 0.0, '>= 0'),
            ('periodic_pos_n', 0.0 <= self.periodic_pos_n <= self.coulomb_pos_n,
             'in [0, coulomb_pos_n] (friction must not change sign)'),
            ('periodic_neg_n', 0.0 <= self.periodic_neg_n <= self.coulomb_neg_n,
             'in [0, coulomb_neg_n] (friction must not change sign)'),
            ('periodic_freq_radpm', self.periodic_freq_radpm >= 0.0, '>= 0'),
            ('ripple_n', self.ripple_n >= 0.0, '>= 0'),
            ('da_gain_counts_per_n', self.da_gain_counts_per_n > 0.0, '> 0'),
            ('encoder_scale_m_per_count', self.encoder_scale_m_per_count > 0.0, '> 0'),
        ]
        for name, ok, rng in checks:
            value = getattr(self, name)
            if not (ok and math.isfinite(value)):
                raise ValueError(f'plant.{axis}.{name} = {value!r} is out of range; allowed: {rng}')
        for name in ('periodic_phase_pos_rad', 'periodic_phase_neg_rad', 'encoder_offset_m'):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f'plant.{axis}.{name} must be finite')


@dataclass(frozen=True)
class RigParams:
    """The whole emulated rig: two axes, the DA converter, the ripple switch, and the real
    rig's effects beyond the Appendix (rig_effects.AxisEffects per axis, and the DA codes'
    transport delay), all off by default."""

    x: AxisParams
    y: AxisParams
    sample_period_s: float = 0.005
    da_min: int = -2048               # lowest DA code [counts]
    da_max: int = 2047                # highest DA code [counts]
    ripple_enabled: bool = True
    effects: tuple = (AxisEffects(), AxisEffects())
    delay_samples: int = 0            # the DA code is applied this many samples late

    @property
    def appendix(self) -> bool:
        """Every effect off: the Appendix model, integrated exactly."""
        return self.delay_samples == 0 and not any(e.active for e in self.effects)

    def validate(self) -> None:
        """Raise ValueError naming the first parameter out of range."""
        self.x.validate('x')
        self.y.validate('y')
        for name, axis, e in (('x', self.x, self.effects[0]), ('y', self.y, self.effects[1])):
            e.validate(name, max(axis.periodic_pos_n, axis.periodic_neg_n),
                       min(axis.coulomb_pos_n, axis.coulomb_neg_n))
        if not 0 <= self.delay_samples <= 50:
            raise ValueError(f'rig.delay_samples = {self.delay_samples!r} is out of range; '
                             'allowed: [0, 50]')
        if not (1.0 / SAMPLE_RATE_MAX_HZ - 1e-12 <= self.sample_period_s
                <= 1.0 / SAMPLE_RATE_MIN_HZ + 1e-12):
            raise ValueError(f'sample_rate_hz = {1.0 / self.sample_period_s if self.sample_period_s > 0 else 0.0!r} '
                             f'is out of range; allowed: {SAMPLE_RATE_MIN_HZ:g} .. '
                             f'{SAMPLE_RATE_MAX_HZ:g} Hz')
        if not self.da_min < 0 < self.da_max:
            raise ValueError(f'da_min = {self.da_min}, da_max = {self.da_max}: need da_min < 0 < da_max')
