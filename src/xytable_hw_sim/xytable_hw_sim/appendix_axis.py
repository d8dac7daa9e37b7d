"""One axis of the XY-table model of the paper's Appendix: its friction level and its exact
sampled-data integration with zero-velocity detection (pure; :class:`plant.XYTablePlant` holds
two of them).

Model per axis (Appendix, z the position, dz its velocity, u the DA setpoint)::

    W := a_c + b_p sin(w_p z + (phi+ + phi-)/2 + (phi+ - phi-)/2 sgn dz)
    V := a_v dz
    F := u / K + 2 a_n (rand - 0.5)
    if dz = 0:  if |E| > W: W := W sgn E  else W := E
                if |F| > W: W := W sgn F  else W := F
    else:       W := W sgn dz
    ddz := (F - W - V) / theta
    pos := round((z - off) / fac)

How the pseudo-code is read here:

* ``E`` and ``F`` are the same force. The axes move in the horizontal plane, with no gravity
  and no other external force, so the only force that can break the axis away is the applied
  amplifier force plus the torque ripple, F. The two ``if`` lines are one stick/breakaway test
  written twice (the first is the generic form with an external force E, the second its
  instance E = F); applying the second after the first changes nothing once E = F.
* At rest (dz = 0) sgn dz = 0, so the breakaway level W uses the mean phase (and the mean of
  the + and - amplitudes, which Table 2 gives equal). If |F| exceeds it the axis breaks away in
  the direction of F against the friction W sgn F; otherwise it sticks (static friction = F).
* u is held over the sample (zero-order hold of the DA converter); the torque-ripple draw is
  held over the sample; the periodic part of W is held over each (sub)interval, evaluated at
  the subinterval's start. With these held, dz obeys a linear first-order ODE,
      theta ddz = F - d W - a_v dz,   d = direction of motion,
  which is integrated exactly. When the velocity reaches zero inside the sample, the
  integration stops there, W is evaluated again at rest, and the rest of the sample is either
  stuck or integrated in the new direction of motion. The axis may stick for part of a sample.
* rand is uniform on [0, 1) (Python's Mersenne Twister, seeded); the paper says (0, 1); the
  endpoint has probability 2**-53 and does not matter.
* round() rounds half away from zero (floor(x + 0.5) for the sign), not Python's banker's round.

Units are SI throughout (the Table 2 conversion lives in ``table2.py``).
"""
from __future__ import annotations

from dataclasses import dataclass
import math

from xytable_hw_sim.rig_params import AxisParams


@dataclass
class AxisState:
    """State of one axis: position z [m] and velocity dz [m/s]."""

    position_m: float
    velocity_mps: float = 0.0


@dataclass
class AxisStep:
    """What happened to one axis over one sample (for the truth topic)."""

    motor_force_n: float = 0.0        # u / K over the sample [N]
    disturbance_n: float = 0.0        # 2 a_n (rand - 0.5) over the sample [N]
    friction_n: float = 0.0           # W + V at the end of the sample [N]
    stuck: bool = True                # at rest at the end of the sample
    reversals: int = 0                # zero-velocity instants inside the sample


def _sgn(v: float) -> float:
    return 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)


def round_half_away(x: float) -> int:
    """Round to the nearest integer, halves away from zero (the encoder's round())."""
    return int(math.floor(x + 0.5)) if x >= 0.0 else -int(math.floor(-x + 0.5))


def coulomb_periodic_level(p: AxisParams, z: float, direction: float) -> float:
    """Return W = a_c + b_p sin(w_p z + phi) for a direction of motion (+1, -1, or 0 at rest)."""
    if direction > 0.0:
        a_c, b_p, phi = p.coulomb_pos_n, p.periodic_pos_n, p.periodic_phase_pos_rad
    elif direction < 0.0:
        a_c, b_p, phi = p.coulomb_neg_n, p.periodic_neg_n, p.periodic_phase_neg_rad
    else:  # sgn(0) = 0: the mean of the two directions
        a_c = 0.5 * (p.coulomb_pos_n + p.coulomb_neg_n)
        b_p = 0.5 * (p.periodic_pos_n + p.periodic_neg_n)
        phi = 0.5 * (p.periodic_phase_pos_rad + p.periodic_phase_neg_rad)
    return a_c + b_p * math.sin(p.periodic_freq_radpm * z + phi)


def _advance(m: float, a_v: float, force: float, z: float, v: float, t: float,
             ) -> tuple[float, float]:
    """Integrate m ddz = force - a_v dz exactly over t; return (z, dz)."""
    if a_v > 0.0:
        tau = m / a_v
        v_ss = force / a_v
        decay = -math.expm1(-t / tau)        # 1 - exp(-t/tau), accurate for small t
        return z + v_ss * t + (v - v_ss) * tau * decay, v_ss + (v - v_ss) * (1.0 - decay)
    acc = force / m
    return z + v * t + 0.5 * acc * t * t, v + acc * t


def _time_to_stop(m: float, a_v: float, force: float, v: float) -> float:
    """Time until dz reaches 0 under m ddz = force - a_v dz, or inf if it never does."""
    if v == 0.0:
        return math.inf
    if a_v > 0.0:
        v_ss = force / a_v
        if v_ss * v >= 0.0:                  # decays towards a steady state of the same sign
            return math.inf
        return (m / a_v) * math.log1p(-v / v_ss)   # tau ln(1 - v/v_ss), v/v_ss < 0
    acc = force / m
    if acc * v >= 0.0:
        return math.inf
    return -v / acc


def step_axis(p: AxisParams, s: AxisState, force_n: float, dt_s: float) -> AxisStep:
    """Advance one axis over dt_s under the held total force F = u/K + ripple (in place).

    Implements the Appendix's sampled-data integration with zero-velocity detection;
    returns the per-sample record. ``force_n`` is F, the amplifier force plus torque ripple.
    """
    out = AxisStep()
    t_left = dt_s
    z, v = s.position_m, s.velocity_mps
    friction = 0.0
    while True:
        if v == 0.0:
            w_rest = coulomb_periodic_level(p, z, 0.0)
            if abs(force_n) <= w_rest:       # sticks: static friction balances F
                friction = force_n
                break
            d = _sgn(force_n)                # breaks away in the direction of F
            w = w_rest
        else:
            d = _sgn(v)
            w = coulomb_periodic_level(p, z, d)
        a_v = p.viscous_pos_nspm if d > 0.0 else p.viscous_neg_nspm
        net = force_n - d * w
        t_stop = _time_to_stop(p.mass_kg, a_v, net, v)
        if t_stop < t_left:
            z, _ = _advance(p.mass_kg, a_v, net, z, v, t_stop)
            v = 0.0
            t_left -= t_stop
            out.reversals += 1
            continue
        z, v = _advance(p.mass_kg, a_v, net, z, v, t_left)
        friction = d * w + a_v * v
        break
    s.position_m, s.velocity_mps = z, v
    out.friction_n = friction
    out.stuck = v == 0.0
    return out
