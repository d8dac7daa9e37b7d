"""The controller's per-sample arithmetic in numba kernels: the ``compiled`` engine's core.

The reference is the pure-Python controller (:mod:`xytable_control.controller`, ``kalman``,
``adaptation``, ``friction_model``). Each kernel repeats one of its methods operation for
operation, in the same order, in nopython mode without fast-math (no reassociation, no fused
multiply-adds, the same libm ``sin`` and ``cos``), so the results are bit-identical to it:

=====================  ==============================================================
kernel                 reference
=====================  ==============================================================
:func:`measure_axis`   ``XYTableController._measure`` (Kalman correct, then predict)
:func:`predict_axis`   ``SteadyStateKalman.predict`` with ``_kalman_force`` and
                       ``_prediction_mass``
:func:`law_step`       ``XYTableController._step`` (eqs. (5)-(6), DA rounding and
                       saturation; the adaptation steps are queued in ``deferred``)
:func:`adapt`          ``XYTableController._adapt`` over the queued steps (eq. (7), the
                       robust options, the covariance gain of ``adaptation.covariance_step``)
:func:`bridge`         ``XYTableController.bridge`` (time updates only)
=====================  ==============================================================

The state and the constants are arrays (the layouts below), packed from a reference
controller by :class:`xytable_control.compiled.CompiledController`, which is what the node and
the headless engine use. Units are the reference's: SI, forces in N, DA in counts.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

# law[]: the float constants of the law (what XYTableController derives from its config)
(L_LAMBDA, L_KV, L_FREQ, L_KALMAN_MASS, L_BAND_LO, L_BAND_HI, L_HALF_DT, L_DT, L_DEAD_ZONE,
 L_LEAKAGE, L_FORGET, L_BOUND, L_COV_SCALE, L_DA_MIN, L_DA_MAX) = (0, 1, 3, 5, 7, 8, 9, 10, 11,
                                                                   12, 13, 14, 15, 17, 18)
LAW_SIZE = 19
# flags[]: the switches of the configuration (0 or 1)
(F_ADAPTED_MASS, F_ADAPTIVE, F_PROJECTION, F_DIRECTION_DEPENDENT, F_FREEZE_ON_SATURATION,
 F_NET_INPUT, F_SWITCH_REFERENCE, F_COVARIANCE) = range(8)
FLAGS_SIZE = 8
# force[]: applied force x, y for [t_k, t_(k+1)) [N], model friction x, y [N], initialised
FORCE_SIZE = 5
# deferred[axis, :]: queued, positive, ddq_r, the regressor row y (4), s
DEFERRED_SIZE = 8
# out[axis, :]: da, force [N], saturated, measured q [m], predicted q [m], dq [m/s], s [m/s]
(O_DA, O_FORCE, O_SATURATED, O_MEASURED, O_POSITION, O_VELOCITY, O_S) = range(7)
OUT_SIZE = 7
# inp[]: counts x, y, then q_d, dq_d, ddq_d (x, y each) of the reference at t_(k+1)
INPUT_SIZE = 8


@njit(cache=True)
def friction_index(axis, positive):
    """friction_model.friction_index."""
    return 2 + 4 * axis + (0 if positive else 8)


@njit(cache=True)
def predict_axis(axis, kx, kn, ka, kb, kbu, kmass, law, flags, theta, force):
    """One Kalman time update of an axis with the force applied and the prediction's mass."""
    nominal = law[L_KALMAN_MASS + axis]
    if flags[F_ADAPTED_MASS]:
        mass = min(max(theta[axis], law[L_BAND_LO] * nominal), law[L_BAND_HI] * nominal)
    else:
        mass = nominal
    u = force[axis] - force[2 + axis]
    if mass == kmass[axis]:
        b0, b1, b2 = kb[axis, 0], kb[axis, 1], kb[axis, 2]
    else:
        b0, b1, b2 = kbu[axis, 0] / mass, kbu[axis, 1] / mass, kbu[axis, 2] / mass
    if kn[axis] == 3:
        x0, x1, x2 = kx[axis, 0], kx[axis, 1], kx[axis, 2]
        kx[axis, 0] = ka[axis, 0, 0] * x0 + ka[axis, 0, 1] * x1 + ka[axis, 0, 2] * x2 + b0 * u
        kx[axis, 1] = ka[axis, 1, 0] * x0 + ka[axis, 1, 1] * x1 + ka[axis, 1, 2] * x2 + b1 * u
        kx[axis, 2] = ka[axis, 2, 0] * x0 + ka[axis, 2, 1] * x1 + ka[axis, 2, 2] * x2 + b2 * u
    else:
        x0, x1 = kx[axis, 0], kx[axis, 1]
        kx[axis, 0] = 0.0 + ka[axis, 0, 0] * x0 + ka[axis, 0, 1] * x1 + b0 * u
        kx[axis, 1] = 0.0 + ka[axis, 1, 0] * x0 + ka[axis, 1, 1] * x1 + b1 * u


@njit(cache=True)
def measure_axis(axis, counts, cal, kx, kn, ka, kb, kbu, kl, kmass, law, flags, theta, force):
    """Correct an axis' filter with its encoder counts, predict t_(k+1); return z [m]."""
    z = cal[axis, 0] + cal[axis, 1] * counts
    nk = kn[axis]
    if force[4] == 0.0:                  # not initialised: restart at rest at z
        kx[axis, 0] = z
        for i in range(1, nk):
            kx[axis, i] = 0.0
    e = z - kx[axis, 0]
    for i in range(nk):
        kx[axis, i] += kl[axis, i] * e
    predict_axis(axis, kx, kn, ka, kb, kbu, kmass, law, flags, theta, force)
    return z


@njit(cache=True)
def bridge(samples, kx, kn, ka, kb, kbu, kmass, law, flags, theta, force):
    """Samples that never arrived: time updates with the force still applied."""
    if force[4] == 0.0:
        return
    for _ in range(samples):
        for axis in range(2):
            predict_axis(axis, kx, kn, ka, kb, kbu, kmass, law, flags, theta, force)


@njit(cache=True)
def law_step(inp, adapt_now, cal, kx, kn, ka, kb, kbu, kl, kmass, law, flags, theta, force,
             deferred, out):
    """One sample of the law for both axes: fills ``out``, queues the adaptation steps in
    ``deferred``; False (and zero force, NaN estimates in ``out``) on a non-finite result.

    Over the house's 50 lines on purpose: it is ``XYTableController._step`` written out in
    its order, so that a reader checks one against the other line by line and numba compiles
    the sample without further calls; split, the mirror would match no reference function."""
    lam = law[L_LAMBDA]
    for axis in range(2):
        z = measure_axis(axis, inp[axis], cal, kx, kn, ka, kb, kbu, kl, kmass, law, flags,
                         theta, force)
        q, dq = kx[axis, 0], kx[axis, 1]
        r_vel, r_acc = inp[4 + axis], inp[6 + axis]
        e = inp[2 + axis] - q
        de = r_vel - dq
        ddq_r = r_acc + lam * de
        s = de + lam * e
        positive = dq >= 0.0
        if flags[F_SWITCH_REFERENCE]:
            positive = r_vel + r_acc * law[L_HALF_DT] >= 0.0
        wq = law[L_FREQ + axis] * q
        y0 = 1.0 if positive else -1.0
        y2, y3 = math.sin(wq), math.cos(wq)
        i0 = friction_index(axis, positive)
        g = 0.0
        g += y0 * theta[i0]
        g += dq * theta[i0 + 1]
        g += y2 * theta[i0 + 2]
        g += y3 * theta[i0 + 3]
        f = ddq_r * theta[axis] + g + law[L_KV + axis] * s
        da_real = f * cal[axis, 2]
        if not math.isfinite(da_real):   # the reference's _safe_output: zero current
            for a in range(2):
                force[a] = 0.0
                force[2 + a] = 0.0
                out[a, O_DA] = 0.0
                out[a, O_FORCE] = 0.0
                out[a, O_SATURATED] = 0.0
                out[a, O_POSITION] = math.nan
                out[a, O_VELOCITY] = math.nan
                out[a, O_S] = math.nan
                if a >= axis:
                    out[a, O_MEASURED] = math.nan
            return False
        # clamped as a float: int() of a value beyond int64 wraps here (Python's does not)
        da = np.floor(da_real + 0.5)
        sat = da < law[L_DA_MIN] or da > law[L_DA_MAX]
        da = min(max(da, law[L_DA_MIN]), law[L_DA_MAX])
        queued = adapt_now and not (sat and flags[F_FREEZE_ON_SATURATION] != 0)
        deferred[axis, 0] = 1.0 if queued else 0.0
        deferred[axis, 1] = 1.0 if positive else 0.0
        deferred[axis, 2] = ddq_r
        deferred[axis, 3] = y0
        deferred[axis, 4] = dq
        deferred[axis, 5] = y2
        deferred[axis, 6] = y3
        deferred[axis, 7] = s
        force[axis] = da / cal[axis, 2]
        force[2 + axis] = g if flags[F_NET_INPUT] != 0 else 0.0
        out[axis, O_DA] = da
        out[axis, O_FORCE] = f
        out[axis, O_SATURATED] = 1.0 if sat else 0.0
        out[axis, O_MEASURED] = z
        out[axis, O_POSITION] = q
        out[axis, O_VELOCITY] = dq
        out[axis, O_S] = s
    force[4] = 1.0
    return True


@njit(cache=True)
def _covariance_adapt(P, p0, y, nz, forget, bound, theta, idx, c):
    """adaptation.covariance_step and the controller's _adapt_covariance, operation for
    operation: P (9 x 9, symmetric) in place, theta[idx] += c * (P_new y)."""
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
def adapt(law, flags, theta, theta0, gains, lo, hi, deferred, cov_p, cov_p0, cov_idx, cov_nz):
    """The queued adaptation steps, axis x then y (eq. (7), Euler), and the queue emptied."""
    dt = law[L_DT]
    leakage = law[L_LEAKAGE]
    covariance = flags[F_COVARIANCE] != 0
    direction_dependent = flags[F_DIRECTION_DEPENDENT] != 0
    y9 = np.zeros(9)
    for axis in range(2):
        if deferred[axis, 0] == 0.0:
            continue
        deferred[axis, 0] = 0.0
        s = deferred[axis, 7]
        if not flags[F_ADAPTIVE] or abs(s) < law[L_DEAD_ZONE]:
            continue
        positive = deferred[axis, 1] != 0.0
        i0 = friction_index(axis, positive)
        if covariance:
            plus = positive or not direction_dependent
            y9[0] = deferred[axis, 2]
            for j in range(4):
                y9[1 + j] = deferred[axis, 3 + j] if plus else 0.0
                y9[5 + j] = 0.0 if plus else deferred[axis, 3 + j]
            _covariance_adapt(cov_p[axis], cov_p0[axis], y9, cov_nz[0 if plus else 1],
                              law[L_FORGET], law[L_BOUND], theta, cov_idx[axis],
                              dt * law[L_COV_SCALE + axis] * s)
            for j in range(5):
                i = axis if j == 0 else i0 + j - 1
                if leakage and gains[i] != 0.0:
                    theta[i] -= dt * leakage * (theta[i] - theta0[i])
            if flags[F_PROJECTION]:
                for j in range(9):
                    i = cov_idx[axis, j]
                    theta[i] = min(max(theta[i], lo[i]), hi[i])
        else:
            for j in range(5):
                i = axis if j == 0 else i0 + j - 1
                if gains[i] == 0.0:
                    continue
                theta[i] += dt * (gains[i] * deferred[axis, 2 + j] * s
                                  - leakage * (theta[i] - theta0[i]))
            if flags[F_PROJECTION]:
                for j in range(5):
                    i = axis if j == 0 else i0 + j - 1
                    theta[i] = min(max(theta[i], lo[i]), hi[i])
        if not direction_dependent:      # the + and - sets are one set
            ip, ineg = friction_index(axis, True), friction_index(axis, False)
            src, dst = (ip, ineg) if positive or covariance else (ineg, ip)
            for j in range(4):
                theta[dst + j] = theta[src + j]
