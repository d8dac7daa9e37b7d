"""The real rig's effects on one axis as parameters (all off by default), with their checks:
what :mod:`rig_dynamics` integrates. The physics and the reasoning for each value are in
:mod:`rig_dynamics` and ``docs/rig/``."""
from __future__ import annotations

from dataclasses import dataclass, fields
import math


@dataclass(frozen=True)
class AxisEffects:
    """The rig's effects on one axis (all off by default)."""

    resonance_hz: float = 0.0            # first resonance of the transmission [Hz]; 0: rigid
    resonance_damping: float = 0.1       # its damping ratio [-]
    motor_mass_fraction: float = 0.3     # share of theta on the motor side [-]
    encoder_side: str = 'motor'          # where the encoder is: motor | carriage
    carriage_friction_share: float = 0.0  # share of Coulomb and viscous friction at the carriage
    backlash_m: float = 0.0              # dead band of the transmission [m]
    current_loop_hz: float = 0.0         # current-loop bandwidth (-3 dB) [Hz]; 0: ideal
    current_loop_order: int = 1          # 1 | 2
    current_loop_damping: float = 0.7    # second order: damping ratio [-]
    stribeck_ratio: float = 1.0          # breakaway over Coulomb force [-]; 1: no Stribeck term
    stribeck_velocity_mps: float = 0.005  # Stribeck velocity v_s [m/s]
    coulomb_drift: float = 0.0           # bound of the relative Coulomb drift [-]; 0: none
    coulomb_drift_rate_per_s: float = 0.0  # its RMS rate [1/sqrt(s)]

    @property
    def active(self) -> bool:
        """Any effect on (the Appendix's exact integration does not apply)."""
        return (self.resonance_hz > 0.0 or self.current_loop_hz > 0.0
                or self.stribeck_ratio != 1.0 or self.coulomb_drift > 0.0)

    def validate(self, axis: str, periodic_n: float, coulomb_n: float) -> None:
        """ValueError naming the first effect parameter out of its range."""
        checks = [
            ('resonance_hz', 0.0 <= self.resonance_hz <= 2000.0, '[0, 2000] (0: rigid)'),
            ('resonance_damping', 0.0 <= self.resonance_damping <= 2.0, '[0, 2]'),
            ('motor_mass_fraction', 0.02 <= self.motor_mass_fraction <= 0.98, '[0.02, 0.98]'),
            ('carriage_friction_share', 0.0 <= self.carriage_friction_share <= 1.0, '[0, 1]'),
            ('backlash_m', 0.0 <= self.backlash_m <= 0.01, '[0, 0.01]'),
            ('current_loop_hz', 0.0 <= self.current_loop_hz <= 1e5, '[0, 100000] (0: ideal)'),
            ('current_loop_order', self.current_loop_order in (1, 2), '1 | 2'),
            ('current_loop_damping', 0.05 <= self.current_loop_damping <= 5.0, '[0.05, 5]'),
            ('stribeck_ratio', 1.0 <= self.stribeck_ratio <= 5.0, '[1, 5] (1: none)'),
            ('stribeck_velocity_mps', 1e-5 <= self.stribeck_velocity_mps <= 1.0, '[1e-5, 1]'),
            ('coulomb_drift', 0.0 <= self.coulomb_drift <= 0.9, '[0, 0.9]'),
            ('coulomb_drift_rate_per_s', 0.0 <= self.coulomb_drift_rate_per_s <= 10.0,
             '[0, 10]'),
        ]
        for name, ok, allowed in checks:
            value = getattr(self, name)
            if not ok or (isinstance(value, float) and not math.isfinite(value)):
                raise ValueError(f'rig.{axis}.{name} = {value!r} is out of range; allowed: '
                                 f'{allowed}')
        if self.encoder_side not in ('motor', 'carriage'):
            raise ValueError(f'rig.{axis}.encoder_side = {self.encoder_side!r}; allowed: motor '
                             '| carriage')
        if self.resonance_hz == 0.0 and (self.backlash_m > 0.0
                                         or self.carriage_friction_share > 0.0
                                         or self.encoder_side != 'motor'):
            raise ValueError(f'rig.{axis}: backlash_m, carriage_friction_share and '
                             'encoder_side need a flexible transmission; set '
                             f'rig.{axis}.resonance_hz > 0')
        motor_coulomb = (1.0 - self.carriage_friction_share) * coulomb_n
        if periodic_n > motor_coulomb + 1e-12:
            raise ValueError(f'rig.{axis}.carriage_friction_share = '
                             f'{self.carriage_friction_share:g} leaves {motor_coulomb:g} N of '
                             f'Coulomb friction on the motor side, less than its periodic '
                             f'amplitude {periodic_n:g} N (friction must not change sign); '
                             'lower the share')


EFFECT_FIELDS = [f.name for f in fields(AxisEffects)]
