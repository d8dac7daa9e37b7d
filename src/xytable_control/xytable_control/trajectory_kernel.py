"""The reference of :mod:`trajectory` for a run of samples in one numba kernel (the
trajectory node's chunks).

:func:`reference_rows` repeats ``trajectory.angle_law`` and ``trajectory.reference_at``
operation for operation, in nopython mode without fast-math (the same libm ``sin``, ``cos``
and ``pow``, Python's float floor division), so its values are bit-identical to theirs
(``test_trajectory_kernel.py``: every sample of whole runs). In Python the reference costs the
trajectory node some 5 us a sample, most of its time in a composed rig.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from xytable_contract.codes import (REFERENCE_HOLD as PHASE_HOLD, REFERENCE_PATH as PHASE_PATH,
                                    REFERENCE_RUN_IN as PHASE_RUN_IN)

# p[]: the constants (trajectory.TrajectoryParams and its derived times)
(P_OMEGA, P_RUN_IN, P_PATH_START, P_CYCLES, P_CYCLE, P_RADIUS, P_CENTER_X, P_CENTER_Y,
 P_PSI0) = range(9)
P_SIZE = 9


def pack_params(p) -> np.ndarray:
    """A TrajectoryParams as the kernel's ``p``."""
    return np.array([p.omega_rad_s, p.run_in_s, p.path_start_s, float(p.cycles), p.cycle_s,
                     p.radius_m, p.center_x_m, p.center_y_m, p.psi0_rad])


@njit(cache=True)
def _smooth(u):
    """trajectory._smooth."""
    u = min(max(u, 0.0), 1.0)
    s = u * u * u * (10.0 + u * (-15.0 + 6.0 * u))
    integral = math.pow(u, 4.0) * (2.5 + u * (-3.0 + u))      # Python's u ** 4: libm pow
    ds = 30.0 * u * u * (1.0 - u) * (1.0 - u)
    return s, integral, ds


@njit(cache=True)
def _angle_law(p, t):
    """trajectory.angle_law: psi, dpsi, ddpsi, phase, cycle."""
    w, tr = p[P_OMEGA], p[P_RUN_IN]
    cycles = np.int64(p[P_CYCLES])
    t_path = t - p[P_PATH_START]
    if t_path < -tr:
        return -0.5 * w * tr, 0.0, 0.0, PHASE_RUN_IN, 0
    if t_path < 0.0:
        u = (t_path + tr) / tr
        s, integ, ds = _smooth(u)
        return w * tr * (integ - 0.5), w * s, w * ds / tr, PHASE_RUN_IN, 0
    t_cycles = cycles * p[P_CYCLE]
    if t_path < t_cycles:
        cycle = min(np.int64(t_path // p[P_CYCLE]) + 1, cycles)
        return w * t_path, w, 0.0, PHASE_PATH, cycle
    psi_end = w * t_cycles
    t_out = t_path - t_cycles
    if t_out < tr:
        u = t_out / tr
        s, integ, ds = _smooth(1.0 - u)
        return psi_end + w * tr * (0.5 - integ), w * s, -w * ds / tr, PHASE_HOLD, cycles
    return psi_end + 0.5 * w * tr, 0.0, 0.0, PHASE_HOLD, cycles


@njit(cache=True)
def reference_rows(p, first, dt, pos, vel, acc, phase, cycle):
    """Samples first .. first + len(pos) - 1 at t_k = k dt into pos, vel, acc (n x 2), phase
    and cycle (n): trajectory.reference_at for each."""
    r = p[P_RADIUS]
    for i in range(pos.shape[0]):
        psi, dpsi, ddpsi, ph, cy = _angle_law(p, (first + i) * dt)
        phase[i], cycle[i] = ph, cy
        for axis in range(2):
            center = p[P_CENTER_X] if axis == 0 else p[P_CENTER_Y]
            ang = psi + (0.0 if axis == 0 else p[P_PSI0])
            c, s = math.cos(ang), math.sin(ang)
            pos[i, axis] = center - r * c
            vel[i, axis] = r * s * dpsi
            acc[i, axis] = r * c * dpsi * dpsi + r * s * ddpsi
