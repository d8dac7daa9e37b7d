"""Friction identification from an experiment's samples (Section 2.3 of the paper). Pure numpy.

Input per axis: the encoder position q_k at the sample instants [m] and the force commanded
over each interval [t_k, t_(k+1)) [N] (the setpoint / amplifier gain; NaN where unknown), as a
real rig has them. The model is the paper's, per direction d = sgn(dq)::

    m ddq = F - d a_c^d - a_v^d dq - b_p^d d sin(w_p q + phi_p^d) + noise

Integrated over windows of L samples (t_a .. t_b) in which the axis moves one way, it is linear
in the parameters once w_p is fixed::

    sum F_j Ts = m (v_b - v_a) + d a_c T + a_v (q_b - q_a) + p1 sum sin(w q_j) Ts + p2 sum cos(w q_j) Ts

(the emulator holds the harmonic term over a sample interval, as the Appendix says; the
velocities at the window ends come from a symmetric local fit of the positions). w_p is found
by scanning the reduction of the residual over spatial frequency (the residual's periodogram)
and refined. All parameters come from this fit; the paper's view, a line through the
steady-state force-velocity pairs of the constant-velocity cruises (corrected for their small
inertial and harmonic parts), is computed beside it as a check. 95 % intervals from the
residual variance.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np
from xytable_contract.codes import IDENTIFY_PHASE_CRUISE as PHASE_CRUISE

Z95 = 1.959964
NOMINAL_KEYS = ('mass_kg', 'coulomb_pos_n', 'coulomb_neg_n', 'viscous_pos_nspm',
                'viscous_neg_nspm', 'periodic_pos_n', 'periodic_neg_n', 'periodic_freq_radpm',
                'periodic_phase_pos_rad', 'periodic_phase_neg_rad')


@dataclass
class FitOptions:
    """Choices of the analysis (defaults measured on the emulator)."""

    window_samples: int = 4          # L of the window fit
    velocity_halfwidth: int = 1      # local fit of +- this many samples for v at window ends
    #                                  (wider smooths the harmonic out of v: amplitude -8 % at 5)
    min_speed_mps: float = 0.02      # windows slower than this anywhere are left out (stiction)
    period_range_m: tuple[float, float] = (0.01, 0.3)   # searched spatial periods
    cruise_settle_s: float = 0.1     # left out at the start of each cruise


@dataclass
class AxisFit:
    """The identified model of one axis, with 95 % half-widths (same keys)."""

    values: dict
    ci95: dict
    pairs: dict = field(default_factory=dict)          # direction -> (N, 2) [v, F] steady state
    periodogram: tuple = ()                             # (w [rad/m], relative RSS reduction)
    windows: int = 0
    residual_rms_n: float = 0.0
    steady: dict = field(default_factory=dict)          # the pairs' line: key -> (value, 95 %)


def velocities(q: np.ndarray, dt: float, h: int) -> np.ndarray:
    """Velocity at each sample instant from a symmetric least-squares line through +-h
    positions (NaN where the window leaves the data or meets a NaN)."""
    i = np.arange(-h, h + 1)
    c = i / (dt * np.sum(i * i))
    v = np.full(q.shape, np.nan)
    if len(q) > 2 * h:
        v[h:-h] = np.convolve(q, c[::-1], mode='valid')
    return v


def _windows(q, F, v, dt, opt):
    """Start indices and direction of the valid windows."""
    L = opt.window_samples
    n = (len(q) - 1) // L
    starts = np.arange(n) * L
    ok = np.ones(n, bool)
    d = np.zeros(n)
    for j in range(L + 1):
        vj = v[starts + j]
        good = np.isfinite(vj) & (np.abs(vj) > opt.min_speed_mps)
        s = np.sign(np.where(np.isfinite(vj), vj, 0.0))
        if j == 0:
            d = s
        ok &= good & (s == d)
        if j < L:
            ok &= np.isfinite(F[starts + j])
    return starts[ok], d[ok]


def _design(q, F, v, dt, starts, d, w, L):
    """Rows [m, ac+, av+, p1+, p2+, ac-, av-, p1-, p2-] and targets of the window fit."""
    idx = starts[:, None] + np.arange(L)[None, :]
    y = F[idx].sum(axis=1) * dt
    T = L * dt
    dv = v[starts + L] - v[starts]
    dz = q[starts + L] - q[starts]
    X = np.zeros((len(starts), 9))
    X[:, 0] = dv
    pos = d > 0
    for cols, sel, sgn in ((slice(1, 5), pos, 1.0), (slice(5, 9), ~pos, -1.0)):
        block = np.zeros((len(starts), 4))
        block[:, 0] = sgn * T
        block[:, 1] = dz
        if w:
            block[:, 2] = np.sin(w * q[idx]).sum(axis=1) * dt
            block[:, 3] = np.cos(w * q[idx]).sum(axis=1) * dt
        X[sel, cols] = block[sel]
    return X, y


def _solve(X, y):
    keep = np.any(X != 0, axis=0)
    theta = np.zeros(X.shape[1])
    sol, *_ = np.linalg.lstsq(X[:, keep], y, rcond=None)
    theta[keep] = sol
    r = y - X @ theta
    dof = max(len(y) - int(keep.sum()), 1)
    s2 = float(r @ r) / dof
    cov = np.zeros((X.shape[1],) * 2)
    try:
        cov[np.ix_(keep, keep)] = s2 * np.linalg.inv(X[:, keep].T @ X[:, keep])
    except np.linalg.LinAlgError:
        cov[:] = np.nan
    return theta, cov, float(r @ r), r


def _frequency(q, F, v, dt, starts, d, opt):
    """Scan w over the period range; return (w, grid, relative RSS reduction)."""
    L = opt.window_samples
    X0, y = _design(q, F, v, dt, starts, d, 0.0, L)
    _, _, rss0, _ = _solve(X0, y)
    span = float(np.nanmax(q) - np.nanmin(q)) or 1.0
    lo, hi = 2 * math.pi / opt.period_range_m[1], 2 * math.pi / opt.period_range_m[0]
    grid = np.arange(lo, hi, 0.25 * math.pi / span)      # an eighth of a cycle over the span
    power = np.empty(len(grid))
    for i, w in enumerate(grid):
        power[i] = 1.0 - _solve(*_design(q, F, v, dt, starts, d, w, L))[2] / rss0
    best = int(np.argmax(power))
    a, b = grid[max(best - 1, 0)], grid[min(best + 1, len(grid) - 1)]
    gr = (math.sqrt(5) - 1) / 2
    cost = lambda w: _solve(*_design(q, F, v, dt, starts, d, w, L))[2]   # noqa: E731
    for _ in range(40):                                     # golden section on the RSS
        c, e = b - gr * (b - a), a + gr * (b - a)
        if cost(c) < cost(e):
            b = e
        else:
            a = c
    return 0.5 * (a + b), grid, power


def _pairs(q, F, v, dt, phase, opt, theta, w):
    """Steady-state pairs per direction: mean velocity and mean force of each cruise, the
    force corrected for the cruise's (small) inertial and harmonic parts by the window fit."""
    out = {1.0: [], -1.0: []}
    cruise = phase == PHASE_CRUISE
    edges = np.flatnonzero(np.diff(np.r_[0, cruise.astype(int), 0]))
    skip = int(round(opt.cruise_settle_s / dt))
    for a, b in zip(edges[::2], edges[1::2]):
        a += skip
        if b - a < 10 or not np.all(np.isfinite(F[a:b])):
            continue
        T = (b - a) * dt
        vbar = (q[b] - q[a]) / T
        if abs(vbar) < opt.min_speed_mps or not (np.isfinite(v[a]) and np.isfinite(v[b])):
            continue
        d = 1.0 if vbar > 0 else -1.0
        off = 1 if d > 0 else 5
        harmonic = (theta[off + 2] * np.sin(w * q[a:b]) + theta[off + 3] * np.cos(w * q[a:b])).mean()
        out[d].append((vbar, F[a:b].mean() - theta[0] * (v[b] - v[a]) / T - harmonic))
    return {k: np.asarray(p).reshape(-1, 2) for k, p in out.items()}


def _line(p):
    """F = c + k v by least squares; values and 95 % half-widths."""
    if len(p) < 3:
        raise ValueError(f'only {len(p)} steady-state cruises in one direction; the experiment '
                         'needs at least 3 velocity levels')
    X = np.c_[np.ones(len(p)), p[:, 0]]
    sol, *_ = np.linalg.lstsq(X, p[:, 1], rcond=None)
    r = p[:, 1] - X @ sol
    s2 = float(r @ r) / max(len(p) - 2, 1)
    ci = Z95 * np.sqrt(np.diag(s2 * np.linalg.inv(X.T @ X)))
    return sol, ci


def fit_axis(q: np.ndarray, F: np.ndarray, dt: float, phase: np.ndarray,
             opt: FitOptions | None = None) -> AxisFit:
    """Identify one axis from its positions q_k [m], forces F_k over [t_k, t_(k+1)) [N] and
    the experiment's phase per sample."""
    opt = opt or FitOptions()
    q, F = np.asarray(q, float), np.asarray(F, float)
    v = velocities(q, dt, opt.velocity_halfwidth)
    starts, d = _windows(q, F, v, dt, opt)
    if (d > 0).sum() < 20 or (d < 0).sum() < 20:
        raise ValueError(f'only {(d > 0).sum()} / {(d < 0).sum()} moving windows (+ / -): the '
                         'axis hardly moved; check the force levels and the experiment window')
    w, grid, power = _frequency(q, F, v, dt, starts, d, opt)
    X, y = _design(q, F, v, dt, starts, d, w, opt.window_samples)
    theta, cov, rss, r = _solve(X, y)
    se = np.sqrt(np.diag(cov))
    pairs = _pairs(q, F, v, dt, phase, opt, theta, w)
    steady = {}
    for key, p in (('pos', pairs[1.0]), ('neg', -pairs[-1.0])):   # - flipped: F = a_c + a_v |v|
        (c, k), (cc, ck) = _line(p)
        steady.update({f'coulomb_{key}_n': (c, cc), f'viscous_{key}_nspm': (k, ck)})
    vals, ci = {'mass_kg': theta[0]}, {'mass_kg': Z95 * se[0]}
    # Coulomb and viscous: the window fit, whose intervals are about half as wide as those of
    # the steady-state pairs alone (measured); the pairs' line is kept for the report.
    vals.update(coulomb_pos_n=theta[1], viscous_pos_nspm=theta[2], coulomb_neg_n=theta[5],
                viscous_neg_nspm=theta[6])
    ci.update(coulomb_pos_n=Z95 * se[1], viscous_pos_nspm=Z95 * se[2],
              coulomb_neg_n=Z95 * se[5], viscous_neg_nspm=Z95 * se[6])
    for name, off, sgn in (('pos', 1, 1.0), ('neg', 5, -1.0)):
        p1, p2 = sgn * theta[off + 2], sgn * theta[off + 3]  # g- carries -b sin(.): flip back
        b = math.hypot(p1, p2)
        vals[f'periodic_{name}_n'] = b
        vals[f'periodic_phase_{name}_rad'] = math.atan2(p2, p1)
        # delta method: |grad b| = 1 along (p1, p2)/b, |grad phi| = 1/b across it
        sb = math.sqrt(max(se[off + 2] ** 2 * p1 ** 2 + se[off + 3] ** 2 * p2 ** 2, 0.0)) / max(b, 1e-12)
        ci[f'periodic_{name}_n'] = Z95 * sb
        ci[f'periodic_phase_{name}_rad'] = Z95 * sb / max(b, 1e-12)
    vals['periodic_freq_radpm'] = w
    # frequency interval: the curvature of the RSS at its minimum (Gauss-Newton)
    h = 1e-3 * w
    c0 = rss
    cp_ = _solve(*_design(q, F, v, dt, starts, d, w + h, opt.window_samples))[2]
    cm_ = _solve(*_design(q, F, v, dt, starts, d, w - h, opt.window_samples))[2]
    curv = (cp_ - 2 * c0 + cm_) / (h * h)
    s2 = rss / max(len(y) - 9, 1)
    ci['periodic_freq_radpm'] = Z95 * math.sqrt(2 * s2 / curv) if curv > 0 else float('nan')
    return AxisFit({k: float(vals[k]) for k in NOMINAL_KEYS}, {k: float(ci[k]) for k in NOMINAL_KEYS},
                   pairs, (grid, power), len(y), float(np.sqrt(np.mean(r ** 2))) / (
                       opt.window_samples * dt), steady)
