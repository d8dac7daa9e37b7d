"""The identification experiment's configuration (SI): per axis what to run
(:class:`AxisExperiment`) and the whole experiment (:class:`ExperimentConfig`), each with its
checks; built from the node's parameters by :mod:`identify_settings`, run by
:mod:`identification`."""
from __future__ import annotations

from dataclasses import dataclass

from xytable_control.controller_config import AxisCalibration

AXES = ('x', 'y')


@dataclass(frozen=True)
class AxisExperiment:
    """The experiment of one axis (SI)."""

    window_m: tuple[float, float]           # the strokes stay within [lo, hi] [m]
    velocity_levels_mps: tuple[float, ...]  # cruise speeds of the constant-velocity strokes
    accel_mps2: float                       # acceleration of the strokes' profiles
    force_levels_n: tuple[float, ...]       # constant forces (as DA levels) of the open-loop strokes
    kp_npm: float                           # PD of the position loop [N/m]
    kd_nspm: float                          # [N s/m]
    repeats: int = 1                        # constant-velocity strokes per level and direction
    force_slot_s: float = 3.0               # length of one constant-DA stroke with its stop [s]

    def validate(self, name: str) -> None:
        lo, hi = self.window_m
        if not hi - lo > 0.05:
            raise ValueError(f'identification.{name}: window [{lo:g}, {hi:g}] m is shorter than '
                             '0.05 m; give the lower and the upper end of the travel to use')
        if not self.velocity_levels_mps or min(self.velocity_levels_mps) <= 0:
            raise ValueError(f'identification.{name}.velocity_levels_mps needs positive speeds')
        if not self.force_levels_n or min(self.force_levels_n) <= 0:
            raise ValueError(f'identification.{name}.force_levels_n needs positive forces')
        for key in ('accel_mps2', 'kp_npm', 'kd_nspm', 'force_slot_s'):
            if not getattr(self, key) > 0:
                raise ValueError(f'identification.{name}.{key} must be > 0')
        if self.repeats < 1:
            raise ValueError(f'identification.{name}.repeats must be >= 1')


@dataclass(frozen=True)
class ExperimentConfig:
    """The whole experiment: which axes, each axis' plan, the rig's scaling."""

    sample_period_s: float
    calibration: tuple[AxisCalibration, AxisCalibration]
    axes: tuple[AxisExperiment, AxisExperiment]
    identify: tuple[str, ...] = AXES         # which axes, in order
    hold_s: float = 0.4                      # rest between strokes [s]
    da_min: int = -2048
    da_max: int = 2047

    def validate(self) -> None:
        if not self.identify or any(a not in AXES for a in self.identify):
            raise ValueError(f'identification axes {self.identify!r}: allowed x, y or both')
        for name, ax in zip(AXES, self.axes):
            ax.validate(name)
        if self.hold_s <= 0:
            raise ValueError('identification.hold_s must be > 0')
