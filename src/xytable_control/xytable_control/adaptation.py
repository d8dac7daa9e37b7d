"""The adapted parameter vector's start, gains and bounds (pure).

Adaptation gains (tuning rule). The paper starts from the Niemeyer-Slotine (1991) rule and
detunes it; it does not print the rule. We use the quasi-static form of the error equation,
M ds/dt + K_v s = -Y theta~: for slow parameter errors s ~ -Y theta~ / K_v, and (7) becomes
d theta~_i/dt ~ -gamma_i E[Y_i^2] theta~_i / K_v, a first-order convergence with time constant
T_a when gamma_i = K_v / (T_a E[Y_i^2]). E[Y_i^2] is the mean square of the regressor entry
over the design excitation (RMS velocity and acceleration of the task; the Coulomb and
harmonic entries have mean squares 1 and 1/2, halved for direction-dependent sets that are
active half the time). ``convergence_time_s`` (T_a) is the one tuning knob; ``detune`` divides
all gains; ``gains`` overrides them one by one.
"""
from __future__ import annotations

from xytable_control.controller_config import ControllerConfig
from xytable_control.friction_model import class_mask, friction_index, N_PARAMS, nominal_vector


def initial_estimate(cfg: ControllerConfig) -> list[float]:
    """theta^(t0): 0 for PD, else the file's vector or a fraction of the nominal model (masked)."""
    if cfg.mode == 'pd':
        return [0.0] * N_PARAMS
    mask = class_mask(cfg.friction_model)
    if cfg.initial_parameters is not None:
        base = list(cfg.initial_parameters)
        frac = 1.0
    else:
        base = nominal_vector(*cfg.nominal)
        frac = cfg.initial_fraction
    theta = [frac * v if m else 0.0 for v, m in zip(base, mask)]
    if not cfg.direction_dependent:     # one set for both directions: use the mean
        for axis in (0, 1):
            ip, ineg = friction_index(axis, True), friction_index(axis, False)
            for j in range(4):
                mean = 0.5 * (theta[ip + j] + theta[ineg + j])
                theta[ip + j] = theta[ineg + j] = mean
    return theta


def adaptation_gains(cfg: ControllerConfig) -> list[float]:
    """Gamma^-1 diagonal (18), by the quasi-static convergence-time rule (module docstring)."""
    if cfg.mode != 'adaptive':
        return [0.0] * N_PARAMS
    mask = class_mask(cfg.friction_model)
    if cfg.gains is not None:
        return [g if m else 0.0 for g, m in zip(cfg.gains, mask)]
    active = 0.5 if cfg.direction_dependent else 1.0
    ms = (active, active * cfg.design_velocity_rms_mps ** 2, 0.5 * active, 0.5 * active)
    gains = [0.0] * N_PARAMS
    for axis in (0, 1):
        kv = cfg.kv(axis)
        gains[axis] = kv / (cfg.convergence_time_s * cfg.design_accel_rms_mps2 ** 2)
        for positive in (True, False):
            i = friction_index(axis, positive)
            for j in range(4):
                gains[i + j] = kv / (cfg.convergence_time_s * ms[j]) if mask[i + j] else 0.0
    return [g / cfg.detune for g in gains]


def parameter_bounds(cfg: ControllerConfig) -> tuple[list[float], list[float]]:
    """Projection bounds: +-factor*|nominal| (masses and Coulomb levels kept >= 0)."""
    nom = nominal_vector(*cfg.nominal)
    lo, hi = [], []
    for i, v in enumerate(nom):
        span = cfg.projection_factor * abs(v) + 1e-9
        lo.append(-span)
        hi.append(span)
    for axis in (0, 1):
        lo[axis] = 0.0
        for positive in (True, False):
            lo[friction_index(axis, positive)] = 0.0
    return lo, hi
