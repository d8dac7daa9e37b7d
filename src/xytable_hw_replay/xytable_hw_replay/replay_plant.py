"""A recorded encoder stream in the plant's place (pure: no rclpy, no I/O).

The emulator's core (xytable_hw_sim.emulator) steps its plant once a sample with the latched
setpoints and publishes the plant's encoder counts. :class:`ReplayPlant` answers the same calls
with a recording: after k steps its counts are the recording's sample k, whatever current was
commanded (open loop). Past the recording's end it holds its last counts. Positions are the
counts through the encoder scale and offset of the run's Table 2, so the end stops and an
injected obstacle see where the recording was; it cannot be blocked (a recording does not
yield), and the setpoints' saturation against the converter range is counted as the emulator's
is, so /diagnostics reads the same.
"""
from __future__ import annotations

from typing import Sequence


class ReplayPlant:
    """The plant interface of xytable_hw_sim.plant.XYTablePlant over recorded counts."""

    def __init__(self, params, counts: Sequence[tuple[int, int]]) -> None:
        if not len(counts):
            raise ValueError('the recording has no encoder samples')
        self.params = params               # xytable_hw_sim.rig_params.RigParams
        self._counts = [(int(x), int(y)) for x, y in counts]
        self.sample = 0
        self.saturation_count = 0

    def _saturated(self, da: int) -> bool:
        return not self.params.da_min <= int(da) <= self.params.da_max

    def step(self, da_x: int, da_y: int) -> None:
        """One sample: the setpoints are counted, not applied; the next recorded counts."""
        self.saturation_count += int(self._saturated(da_x)) + int(self._saturated(da_y))
        self.sample += 1

    def encoder_counts(self) -> tuple[int, int]:
        return self._counts[min(self.sample, len(self._counts) - 1)]

    @property
    def position_m(self) -> tuple[float, float]:
        cx, cy = self.encoder_counts()
        px, py = self.params.x, self.params.y
        return (px.encoder_offset_m + cx * px.encoder_scale_m_per_count,
                py.encoder_offset_m + cy * py.encoder_scale_m_per_count)

    @property
    def velocity_mps(self) -> tuple[float, float]:
        """The backward difference of the recorded positions [m/s]."""
        if self.sample == 0:
            return 0.0, 0.0
        now, before = self.encoder_counts(), self._counts[min(self.sample - 1,
                                                               len(self._counts) - 1)]
        dt = self.params.sample_period_s
        px, py = self.params.x, self.params.y
        return ((now[0] - before[0]) * px.encoder_scale_m_per_count / dt,
                (now[1] - before[1]) * py.encoder_scale_m_per_count / dt)

    def hit_end_stops(self, limits_m) -> list[str]:
        """The axes found beyond the hardware travel (x_min, x_max, y_min, y_max) [m]."""
        out = []
        for axis, z in zip('xy', self.position_m):
            lo, hi = limits_m[0:2] if axis == 'x' else limits_m[2:4]
            if not lo <= z <= hi:
                out.append(f'{axis} = {z:.4f} m outside [{lo:g}, {hi:g}] m')
        return out

    def block(self, axis: int, at_m: float, side: float) -> bool:
        """A recording cannot be stopped by an obstacle."""
        return False
