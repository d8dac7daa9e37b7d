"""The Appendix plant's sample step in numba kernels: the ``compiled`` engine of the plant.

The reference is :mod:`xytable_hw_sim.appendix_axis` (``step_axis``) with
:mod:`xytable_hw_sim.plant` (``XYTablePlant.step`` and ``encoder_counts`` for the Appendix
plant, without the real rig's effects). Each kernel
repeats its arithmetic operation for operation, in the same order, in nopython mode without
fast-math (the same libm ``sin``, ``expm1`` and ``log1p``), so the results are bit-identical
(``tests/test_headless_jit.py``).

Per axis the plant's parameters are one row of :func:`pack_plant` (columns below, SI) and its
state one row ``[z, v]`` [m, m/s].
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

# parameter columns (per axis)
(P_MASS, P_COULOMB_POS, P_COULOMB_NEG, P_VISCOUS_POS, P_VISCOUS_NEG, P_PERIODIC_POS,
 P_PERIODIC_NEG, P_FREQ, P_PHASE_POS, P_PHASE_NEG, P_RIPPLE, P_DA_GAIN, P_ENCODER_OFFSET,
 P_ENCODER_SCALE) = range(14)


def pack_plant(plant) -> tuple[np.ndarray, np.ndarray]:
    """(parameters (2, 14), state (2, 2)) of an Appendix XYTablePlant."""
    (px, py), (vx, vy) = plant.position_m, plant.velocity_mps
    return plant_rows(plant.params), np.array([[px, vx], [py, vy]])


def plant_rows(params) -> np.ndarray:
    """The parameters (2, 14) of a RigParams' axes."""
    rows = []
    for ap in (params.x, params.y):
        rows.append([ap.mass_kg, ap.coulomb_pos_n, ap.coulomb_neg_n, ap.viscous_pos_nspm,
                     ap.viscous_neg_nspm, ap.periodic_pos_n, ap.periodic_neg_n,
                     ap.periodic_freq_radpm, ap.periodic_phase_pos_rad, ap.periodic_phase_neg_rad,
                     ap.ripple_n, ap.da_gain_counts_per_n, ap.encoder_offset_m,
                     ap.encoder_scale_m_per_count])
    return np.array(rows, dtype=np.float64)


@njit(cache=True)
def _level(p, z, direction):
    """appendix_axis.coulomb_periodic_level: Coulomb + periodic friction level [N]."""
    if direction > 0.0:
        a_c, b_p, phi = p[P_COULOMB_POS], p[P_PERIODIC_POS], p[P_PHASE_POS]
    elif direction < 0.0:
        a_c, b_p, phi = p[P_COULOMB_NEG], p[P_PERIODIC_NEG], p[P_PHASE_NEG]
    else:
        a_c = 0.5 * (p[P_COULOMB_POS] + p[P_COULOMB_NEG])
        b_p = 0.5 * (p[P_PERIODIC_POS] + p[P_PERIODIC_NEG])
        phi = 0.5 * (p[P_PHASE_POS] + p[P_PHASE_NEG])
    return a_c + b_p * math.sin(p[P_FREQ] * z + phi)


@njit(cache=True)
def _advance(m, a_v, force, z, v, t):
    """appendix_axis._advance: (z, v) after t under a constant net force and viscous friction."""
    if a_v > 0.0:
        tau = m / a_v
        v_ss = force / a_v
        decay = -math.expm1(-t / tau)
        return z + v_ss * t + (v - v_ss) * tau * decay, v_ss + (v - v_ss) * (1.0 - decay)
    acc = force / m
    return z + v * t + 0.5 * acc * t * t, v + acc * t


@njit(cache=True)
def _time_to_stop(m, a_v, force, v):
    """appendix_axis._time_to_stop: when the velocity reaches zero (inf: it does not) [s]."""
    if v == 0.0:
        return math.inf
    if a_v > 0.0:
        v_ss = force / a_v
        if v_ss * v >= 0.0:
            return math.inf
        return (m / a_v) * math.log1p(-v / v_ss)
    acc = force / m
    if acc * v >= 0.0:
        return math.inf
    return -v / acc


@njit(cache=True)
def _sgn(v):
    return 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)


@njit(cache=True)
def step_axis(p, state, axis, force_n, dt_s):
    """appendix_axis.step_axis: one axis over dt_s under the held force (state in place); returns
    the friction force at the end of the sample [N]."""
    t_left = dt_s
    z, v = state[axis, 0], state[axis, 1]
    friction = 0.0
    while True:
        if v == 0.0:
            w_rest = _level(p, z, 0.0)
            if abs(force_n) <= w_rest:
                friction = force_n
                break
            d = _sgn(force_n)
            w = w_rest
        else:
            d = _sgn(v)
            w = _level(p, z, d)
        a_v = p[P_VISCOUS_POS] if d > 0.0 else p[P_VISCOUS_NEG]
        net = force_n - d * w
        t_stop = _time_to_stop(p[P_MASS], a_v, net, v)
        if t_stop < t_left:
            z, _v = _advance(p[P_MASS], a_v, net, z, v, t_stop)
            v = 0.0
            t_left -= t_stop
            continue
        z, v = _advance(p[P_MASS], a_v, net, z, v, t_left)
        friction = d * w + a_v * v
        break
    state[axis, 0] = z
    state[axis, 1] = v
    return friction


@njit(cache=True)
def round_half_away(x):
    """appendix_axis.round_half_away."""
    return int(math.floor(x + 0.5)) if x >= 0.0 else -int(math.floor(-x + 0.5))


@njit(cache=True)
def encoder_counts(pp, state, counts):
    """XYTablePlant.encoder_counts into ``counts`` (2, int64)."""
    for axis in range(2):
        p = pp[axis]
        counts[axis] = round_half_away((state[axis, 0] - p[P_ENCODER_OFFSET]) / p[P_ENCODER_SCALE])


@njit(cache=True)
def _saturate(da, limits):
    if da < limits[0]:
        return limits[0], 1
    if da > limits[1]:
        return limits[1], 1
    return da, 0


@njit(cache=True)
def plant_step(pp, state, draw_x, draw_y, ripple_on, da_limits, da_x, da_y, dt, record):
    """XYTablePlant.step for the Appendix plant: the DA setpoints over one sample. ``record``
    (2, 4) gets per axis the applied DA code, saturated (0/1), the motor force and the
    ripple [N]; returns the number of saturated axes."""
    ux, sat_x = _saturate(da_x, da_limits)
    uy, sat_y = _saturate(da_y, da_limits)
    rx = 2.0 * pp[0, P_RIPPLE] * (draw_x - 0.5)
    ry = 2.0 * pp[1, P_RIPPLE] * (draw_y - 0.5)
    if not ripple_on:
        rx = 0.0
        ry = 0.0
    fx = ux / pp[0, P_DA_GAIN]
    fy = uy / pp[1, P_DA_GAIN]
    record[0, 4] = step_axis(pp[0], state, 0, fx + rx, dt)
    record[1, 4] = step_axis(pp[1], state, 1, fy + ry, dt)
    record[0, 0], record[0, 1], record[0, 2], record[0, 3] = ux, sat_x, fx, rx
    record[1, 0], record[1, 1], record[1, 2], record[1, 3] = uy, sat_y, fy, ry
    return sat_x + sat_y
