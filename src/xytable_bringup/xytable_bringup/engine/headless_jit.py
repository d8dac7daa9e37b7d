"""The headless closed loop compiled with numba: the speed path of ``run_headless``.

The pure-Python cores stay the reference: the plant (:mod:`xytable_hw_sim.plant`) and the
controller (:mod:`xytable_control.controller`, ``kalman``, ``friction_model``). This module
repeats their per-sample arithmetic operation for operation, in the same order, in numba's
nopython mode (no fast-math, so no reassociation or fused multiply-adds; the same libm
``sin``, ``expm1`` and ``log1p``), and its results are bit-identical to the reference: tested
in ``tests/test_headless_jit.py`` over modes, friction classes, robustness options, both
adaptation gains, both Kalman models, mass mismatch and sample rates. Everything is packed from the reference
objects themselves (gains, Kalman matrices, the ripple draws of the plant's own generator),
so no value is computed twice in two ways.

Why a compiled path (measured, ``./xytable bench``): the Python loop costs about 26 µs a
sample, 38x real time at 1 kHz, and the sweeps of the adaptation study run thousands of
closed loops. numba is a mainstream wheel on the registries (0.68.1, with llvmlite); it is
imported only when this engine is used, and compiled functions are cached next to this file.

Size: this module and :func:`closed_loop` are over the house's 300-line / 50-line
limits on purpose. ``closed_loop`` is the whole sample loop of the reference cores, plant and
controller, written out operation for operation in their order, so that a reader checks it
against them line by line and numba compiles it as one loop without calls in the per-sample
path; split, the mirror would be spread over helpers that match no reference function. The
one helper, :func:`_covariance_adapt`, matches one: ``adaptation.covariance_step``.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

# plant parameter columns (per axis)
_M, _CP, _CN, _VP, _VN, _BP, _BN, _W, _PP, _PN, _RIP, _K, _OFF, _FAC = range(14)


@njit(cache=True)
def _level(p, z, direction):
    if direction > 0.0:
        a_c, b_p, phi = p[_CP], p[_BP], p[_PP]
    elif direction < 0.0:
        a_c, b_p, phi = p[_CN], p[_BN], p[_PN]
    else:
        a_c = 0.5 * (p[_CP] + p[_CN])
        b_p = 0.5 * (p[_BP] + p[_BN])
        phi = 0.5 * (p[_PP] + p[_PN])
    return a_c + b_p * math.sin(p[_W] * z + phi)


@njit(cache=True)
def _advance(m, a_v, force, z, v, t):
    if a_v > 0.0:
        tau = m / a_v
        v_ss = force / a_v
        decay = -math.expm1(-t / tau)
        return z + v_ss * t + (v - v_ss) * tau * decay, v_ss + (v - v_ss) * (1.0 - decay)
    acc = force / m
    return z + v * t + 0.5 * acc * t * t, v + acc * t


@njit(cache=True)
def _time_to_stop(m, a_v, force, v):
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
def _step_axis(p, state, axis, force_n, dt_s):
    t_left = dt_s
    z, v = state[axis, 0], state[axis, 1]
    while True:
        if v == 0.0:
            w_rest = _level(p, z, 0.0)
            if abs(force_n) <= w_rest:
                break
            d = _sgn(force_n)
            w = w_rest
        else:
            d = _sgn(v)
            w = _level(p, z, d)
        a_v = p[_VP] if d > 0.0 else p[_VN]
        net = force_n - d * w
        t_stop = _time_to_stop(p[_M], a_v, net, v)
        if t_stop < t_left:
            z, _v = _advance(p[_M], a_v, net, z, v, t_stop)
            v = 0.0
            t_left -= t_stop
            continue
        z, v = _advance(p[_M], a_v, net, z, v, t_left)
        break
    state[axis, 0] = z
    state[axis, 1] = v


@njit(cache=True)
def _round_half_away(x):
    return int(math.floor(x + 0.5)) if x >= 0.0 else -int(math.floor(-x + 0.5))


@njit(cache=True)
def _saturate(da, limits):
    if da < limits[0]:
        return limits[0], 1
    if da > limits[1]:
        return limits[1], 1
    return da, 0


@njit(cache=True)
def _friction_index(axis, positive):
    return 2 + 4 * axis + (0 if positive else 8)


@njit(cache=True)
def _covariance_adapt(P, p0, y, nz, forget, bound, theta, idx, c):
    """xytable_control.adaptation.covariance_step and the controller's _adapt_covariance,
    operation for operation: P (9 x 9, symmetric) in place, theta[idx] += c * (P_new y)."""
    n = y.shape[0]
    u = np.zeros(n)
    for i in range(n):
        acc = 0.0
        for j in nz:
            acc += P[i, j] * y[j]
        u[i] = acc
    yu = 0.0
    for j in nz:
        yu += y[j] * u[j]
    den = (1.0 - forget) + forget * yu
    grow = 1.0 / (1.0 - forget)
    fd = forget / den
    for i in range(n):
        if (P[i, i] - fd * u[i] * u[i]) * grow > bound * p0[i]:
            grow = 1.0
            break
    for i in range(n):
        ui = fd * u[i]
        for j in range(i, n):
            v = (P[i, j] - ui * u[j]) * grow
            P[i, j] = v
            P[j, i] = v
    k = grow * (1.0 - forget) / den
    for i in range(n):
        theta[idx[i]] += c * (k * u[i])


@njit(cache=True)
def closed_loop(n, ref_pos, ref_vel, ref_acc, pp, plant_state, draws, ripple_on, plant_da,
                dt, cal, kv, freq, lam, ctl_da, ka, kb, kbu, kmass, kl, kn, kx, pred_mass,
                adapted_mass, band_lo, band_hi, theta, theta0, gains, lo, hi, adaptive,
                dead_zone, leakage, projection, direction_dependent, freeze_on_saturation,
                out_meas, out_true, out_pred, out_theta, out_da, pred0, net_input,
                switch_reference, half_dt, covariance, cov_p, cov_p0, cov_scale, cov_forget,
                cov_bound, cov_idx, cov_nz):
    """The loop of ``run_headless``: per sample k the controller update on the encoder counts
    at t_k and the reference at t_(k+1), then the plant step with the setpoint applied over
    [t_k, t_(k+1)). Fills the out_* arrays; returns the plant's saturation count."""
    applied = np.zeros(2)
    model_friction = np.zeros(2)
    initialised = False
    set_x, set_y = 0, 0
    pred_x, pred_y = pred0[0], pred0[1]
    saturations = 0
    counts = np.zeros(2, np.int64)
    yf = np.zeros(4)
    y9 = np.zeros(9)
    das = np.zeros(2, np.int64)
    for k in range(n):
        for axis in range(2):
            p = pp[axis]
            counts[axis] = _round_half_away((plant_state[axis, 0] - p[_OFF]) / p[_FAC])
        # ---- controller.update(counts, ref[k + 1])
        ok = True
        for axis in range(2):
            z = cal[axis, 0] + cal[axis, 1] * counts[axis]
            nk = kn[axis]
            if not initialised:
                kx[axis, 0] = z
                for i in range(1, nk):
                    kx[axis, i] = 0.0
            e = z - kx[axis, 0]
            for i in range(nk):
                kx[axis, i] += kl[axis, i] * e
            if adapted_mass:
                nominal = pred_mass[axis]
                mass = min(max(theta[axis], band_lo * nominal), band_hi * nominal)
            else:
                mass = pred_mass[axis]
            force = applied[axis] - model_friction[axis]
            if mass == kmass[axis]:
                b0, b1, b2 = kb[axis, 0], kb[axis, 1], kb[axis, 2]
            else:
                b0, b1, b2 = kbu[axis, 0] / mass, kbu[axis, 1] / mass, kbu[axis, 2] / mass
            if nk == 3:
                x0, x1, x2 = kx[axis, 0], kx[axis, 1], kx[axis, 2]
                kx[axis, 0] = ka[axis, 0, 0] * x0 + ka[axis, 0, 1] * x1 + ka[axis, 0, 2] * x2 + b0 * force
                kx[axis, 1] = ka[axis, 1, 0] * x0 + ka[axis, 1, 1] * x1 + ka[axis, 1, 2] * x2 + b1 * force
                kx[axis, 2] = ka[axis, 2, 0] * x0 + ka[axis, 2, 1] * x1 + ka[axis, 2, 2] * x2 + b2 * force
            else:
                x0, x1 = kx[axis, 0], kx[axis, 1]
                kx[axis, 0] = 0.0 + ka[axis, 0, 0] * x0 + ka[axis, 0, 1] * x1 + b0 * force
                kx[axis, 1] = 0.0 + ka[axis, 1, 0] * x0 + ka[axis, 1, 1] * x1 + b1 * force
            q, dq = kx[axis, 0], kx[axis, 1]
            out_meas[k, axis] = z
            e = ref_pos[k + 1, axis] - q
            de = ref_vel[k + 1, axis] - dq
            ddq_r = ref_acc[k + 1, axis] + lam * de
            s = de + lam * e
            positive = dq >= 0.0
            if switch_reference:
                positive = ref_vel[k + 1, axis] + ref_acc[k + 1, axis] * half_dt >= 0.0
            wq = freq[axis] * q
            yf[0] = 1.0 if positive else -1.0
            yf[1] = dq
            yf[2] = math.sin(wq)
            yf[3] = math.cos(wq)
            i0 = _friction_index(axis, positive)
            acc = 0.0
            for j in range(4):
                acc += yf[j] * theta[i0 + j]
            f = ddq_r * theta[axis] + acc + kv[axis] * s
            da_real = f * cal[axis, 2]
            if not math.isfinite(da_real):
                ok = False
                for a in range(axis, 2):
                    out_meas[k, a] = math.nan
                break
            # clamped as a float: int() of a value beyond int64 wraps here (Python's does not)
            da_f = np.floor(da_real + 0.5)       # a float (math.floor gives an int64)
            sat = da_f < ctl_da[0] or da_f > ctl_da[1]
            da = int(min(max(da_f, ctl_da[0]), ctl_da[1]))
            if not (sat and freeze_on_saturation) and adaptive and not abs(s) < dead_zone:
                if covariance:
                    plus = positive or not direction_dependent
                    y9[0] = ddq_r
                    for j in range(4):
                        y9[1 + j] = yf[j] if plus else 0.0
                        y9[5 + j] = 0.0 if plus else yf[j]
                    _covariance_adapt(cov_p[axis], cov_p0[axis], y9, cov_nz[0 if plus else 1],
                                      cov_forget, cov_bound, theta, cov_idx[axis],
                                      dt * cov_scale[axis] * s)
                    for j in range(5):
                        i = axis if j == 0 else i0 + j - 1
                        if leakage and gains[i] != 0.0:
                            theta[i] -= dt * leakage * (theta[i] - theta0[i])
                    if projection:
                        for j in range(9):
                            i = cov_idx[axis, j]
                            theta[i] = min(max(theta[i], lo[i]), hi[i])
                else:
                    for j in range(5):
                        i = axis if j == 0 else i0 + j - 1
                        y = ddq_r if j == 0 else yf[j - 1]
                        if gains[i] == 0.0:
                            continue
                        theta[i] += dt * (gains[i] * y * s - leakage * (theta[i] - theta0[i]))
                    if projection:
                        for j in range(5):
                            i = axis if j == 0 else i0 + j - 1
                            theta[i] = min(max(theta[i], lo[i]), hi[i])
                if not direction_dependent:
                    ip, ineg = _friction_index(axis, True), _friction_index(axis, False)
                    src, dst = (ip, ineg) if positive or covariance else (ineg, ip)
                    for j in range(4):
                        theta[dst + j] = theta[src + j]
            applied[axis] = da / cal[axis, 2]
            model_friction[axis] = acc if net_input else 0.0
            das[axis] = da
        if ok:
            initialised = True
            new_x, new_y = das[0], das[1]
            est_x, est_y = kx[0, 0], kx[1, 0]
        else:                       # the reference's _safe_output: zero current
            applied[0] = 0.0
            applied[1] = 0.0
            model_friction[0] = 0.0
            model_friction[1] = 0.0
            new_x, new_y = 0, 0
            est_x, est_y = math.nan, math.nan
        out_true[k, 0] = plant_state[0, 0]
        out_true[k, 1] = plant_state[1, 0]
        out_pred[k, 0] = pred_x
        out_pred[k, 1] = pred_y
        pred_x, pred_y = est_x, est_y
        for i in range(18):
            out_theta[k, i] = theta[i]
        out_da[k, 0] = new_x
        out_da[k, 1] = new_y
        # ---- plant.step(set_x, set_y)
        ux, sat_x = _saturate(set_x, plant_da)
        uy, sat_y = _saturate(set_y, plant_da)
        saturations += sat_x + sat_y
        rx = 2.0 * pp[0, _RIP] * (draws[k, 0] - 0.5)
        ry = 2.0 * pp[1, _RIP] * (draws[k, 1] - 0.5)
        if not ripple_on:
            rx = 0.0
            ry = 0.0
        fx = ux / pp[0, _K]
        fy = uy / pp[1, _K]
        _step_axis(pp[0], plant_state, 0, fx + rx, dt)
        _step_axis(pp[1], plant_state, 1, fy + ry, dt)
        set_x, set_y = new_x, new_y
    return saturations


def pack_plant(plant) -> tuple[np.ndarray, np.ndarray]:
    """(parameters (2, 14), state (2, 2)) of an XYTablePlant."""
    rows = []
    for ap in (plant.params.x, plant.params.y):
        rows.append([ap.mass_kg, ap.coulomb_pos_n, ap.coulomb_neg_n, ap.viscous_pos_nspm,
                     ap.viscous_neg_nspm, ap.periodic_pos_n, ap.periodic_neg_n,
                     ap.periodic_freq_radpm, ap.periodic_phase_pos_rad, ap.periodic_phase_neg_rad,
                     ap.ripple_n, ap.da_gain_counts_per_n, ap.encoder_offset_m,
                     ap.encoder_scale_m_per_count])
    (px, py), (vx, vy) = plant.position_m, plant.velocity_mps     # the Appendix plant's
    state = np.array([[px, vx], [py, vy]])
    return np.array(rows, dtype=np.float64), state


def run(ctrl, plant, refs, n: int, pred0) -> dict:
    """Run the compiled loop for a reference XYTableController and XYTablePlant (both
    freshly built; they are not advanced). Returns the per-sample arrays."""
    from xytable_control.controller_config import ADAPTED_MASS_BAND
    cfg = ctrl.cfg
    pp, state = pack_plant(plant)
    draws = np.array(plant.ripple_draws(n)).reshape(n, 2)
    ref_pos = np.array([r.position for r in refs], dtype=np.float64)
    ref_vel = np.array([r.velocity for r in refs], dtype=np.float64)
    ref_acc = np.array([r.acceleration for r in refs], dtype=np.float64)
    cal = np.array([[c.encoder_offset_m, c.encoder_scale_m_per_count, c.da_gain_counts_per_n]
                    for c in cfg.calibration])
    ka, kb, kbu, kl, kx = (np.zeros((2, 3, 3)), np.zeros((2, 3)), np.zeros((2, 3)),
                           np.zeros((2, 3)), np.zeros((2, 3)))
    kn = np.zeros(2, np.int64)
    kmass = np.zeros(2)
    for axis, kf in enumerate(ctrl.filters):
        nk, a, b, b_unit, gain, mass = kf.constants()
        kn[axis] = nk
        ka[axis, :nk, :nk] = np.array(a)
        kb[axis, :nk] = b
        kbu[axis, :nk] = b_unit
        kl[axis, :nk] = gain
        kx[axis, :nk] = kf.x
        kmass[axis] = mass
    law = ctrl.law_constants()
    lo, hi = ctrl.bounds
    out = {'meas': np.zeros((n, 2)), 'true': np.zeros((n, 2)), 'pred': np.zeros((n, 2)),
           'theta': np.zeros((n, 18)), 'da': np.zeros((n, 2), np.int64)}
    sat = closed_loop(
        n, ref_pos, ref_vel, ref_acc, pp, state, draws, bool(plant.params.ripple_enabled),
        np.array([plant.params.da_min, plant.params.da_max], np.int64),
        float(plant.params.sample_period_s), cal, np.array(law['kv'], dtype=np.float64),
        np.array(law['freq'], dtype=np.float64), float(law['lambda']),
        np.array([cfg.da_min, cfg.da_max], np.int64), ka, kb, kbu, kmass, kl, kn, kx,
        np.array(law['kalman_mass'], dtype=np.float64), bool(law['adapted_mass']),
        float(ADAPTED_MASS_BAND[0]), float(ADAPTED_MASS_BAND[1]),
        np.array(ctrl.theta, dtype=np.float64), np.array(ctrl.theta0, dtype=np.float64),
        np.array(ctrl.gains, dtype=np.float64), np.array(lo, dtype=np.float64),
        np.array(hi, dtype=np.float64), cfg.mode == 'adaptive', float(cfg.dead_zone_mps),
        float(cfg.leakage_per_s), bool(cfg.projection), bool(cfg.direction_dependent),
        bool(cfg.freeze_on_saturation), out['meas'], out['true'], out['pred'], out['theta'],
        out['da'], np.array(pred0, dtype=np.float64), cfg.kalman_input == 'net',
        cfg.friction_switch == 'reference', 0.5 * cfg.sample_period_s, *_covariance_args(ctrl))
    out['saturations'] = int(sat)
    return out


def _covariance_args(ctrl) -> tuple:
    """The covariance gain's state of a controller, as the loop's arguments (zeros when the
    gain is diagonal)."""
    from xytable_control.adaptation import axis_indices, COVARIANCE_BOUND, NONZERO
    idx = np.array([axis_indices(0), axis_indices(1)], np.int64)
    nz = np.array(NONZERO, np.int64)
    constants = ctrl.covariance_constants()
    if constants is None:
        return (False, np.zeros((2, 9, 9)), np.zeros((2, 9)), np.zeros(2), 0.0,
                COVARIANCE_BOUND, idx, nz)
    p0, scale, forget = constants
    return (True, np.array(ctrl.covariance, dtype=np.float64), np.array(p0, dtype=np.float64),
            np.array(scale, dtype=np.float64), float(forget), float(COVARIANCE_BOUND), idx, nz)
