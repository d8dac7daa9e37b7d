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


# ----------------------------------------------------------------------------------------
# The covariance gain (adaptation.gain = covariance). The rule above gives every parameter
# its own time constant T_a by dividing by the mean square E[Y_i^2] of its regressor entry;
# it ignores the correlations between the entries (the Coulomb entry sign(dq) and the viscous
# entry dq, above all), so a combination of parameters along a poorly excited direction
# converges much slower than T_a. The covariance gain is the same rule with the matrix:
# Gamma = K_v / (T_a detune) R^-1, R a running mean of Y Y^T over the last
# ``covariance_memory_s`` (exponential forgetting), started at diag(E[Y_i^2]) of the design
# excitation, so it starts as the rule and all directions converge with T_a. P = R^-1 is
# kept by the rank-one (Sherman-Morrison) update; where the excitation stops, the forgetting
# would let P grow without bound (wind-up): no entry of P's diagonal grows past
# COVARIANCE_BOUND times its start (the forgetting pauses instead).
COVARIANCE_BOUND = 10.0


NONZERO = ((0, 1, 2, 3, 4), (0, 5, 6, 7, 8))    # y's entries for a + and a - sample


def axis_indices(axis: int) -> list[int]:
    """The 9 parameters of an axis: its inertia, then its + and - friction sets."""
    return [axis] + [friction_index(axis, True) + j for j in range(4)] + \
        [friction_index(axis, False) + j for j in range(4)]


def covariance_scales(cfg: ControllerConfig) -> list[float]:
    """Per axis: the covariance gain's scale K_v / (T_a detune) (follows a retune)."""
    return [cfg.kv(axis) / (cfg.convergence_time_s * cfg.detune) for axis in (0, 1)]


def covariance_start(cfg: ControllerConfig, gains: list[float]) -> tuple[list, list, list]:
    """Per axis: (the scale K_v / (T_a detune), P at the start (9 x 9, diagonal, from the
    rule's gains: P_ii = gamma_i / scale, 0 for the parameters not adapted and, with one set
    for both directions, for the - set), its diagonal)."""
    scales, starts, diagonals = covariance_scales(cfg), [], []
    for axis, scale in enumerate(scales):
        diag = [gains[i] / scale for i in axis_indices(axis)]
        if not cfg.direction_dependent:     # one set: the + slots carry it (the - is a copy)
            diag[5:] = [0.0] * 4
        starts.append([[d if i == j else 0.0 for j, _ in enumerate(diag)]
                       for i, d in enumerate(diag)])
        diagonals.append(diag)
    return scales, starts, diagonals


def covariance_step(P: list, p0: list, y: list, nz: tuple, forget: float) -> list[float]:
    """One sample of the covariance gain for regressor row ``y`` (9 entries, non-zero only at
    the indices ``nz``): updates P (symmetric) in place and returns P_new y, the direction
    (times the scale) theta^ moves along.

    ``forget`` = Ts / covariance_memory_s. The loop order is fixed: the compiled headless
    loop (compiled_kernels.adapt) repeats it operation for operation.
    """
    n = len(y)
    u = [0.0] * n
    for i in range(n):
        row = P[i]
        acc = 0.0
        for j in nz:
            acc += row[j] * y[j]
        u[i] = acc
    yu = 0.0
    for j in nz:
        yu += y[j] * u[j]
    den = (1.0 - forget) + forget * yu
    grow = 1.0 / (1.0 - forget)
    fd = forget / den
    for i in range(n):
        if (P[i][i] - fd * u[i] * u[i]) * grow > COVARIANCE_BOUND * p0[i]:
            grow = 1.0
            break
    for i in range(n):
        row, ui = P[i], fd * u[i]
        for j in range(i, n):
            v = (row[j] - ui * u[j]) * grow
            row[j] = v
            P[j][i] = v
    k = grow * (1.0 - forget) / den
    return [k * ui for ui in u]
