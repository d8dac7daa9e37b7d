"""The controller's linear part as a discrete transfer function, for loop analysis against a
measured frequency response (./xytable frf). Pure (numpy).

Per axis, the controller of :mod:`controller` around a trajectory (the reference, the
feedforward and the friction compensation drop out of the linearisation) is: at sample k,
correct the Kalman prediction x^-_k with the encoder position y_k, predict t_(k+1) with the
force u_k already applied over [t_k, t_(k+1)), and compute from that prediction the force
applied over [t_(k+1), t_(k+2))::

    x^-_(k+1) = A (I - L H) x^-_k + A L y_k + B u_k
    u_(k+1)   = -F x^-_(k+1),     F = [K_v Lambda, K_v + m^ Lambda, 0...]

(f = m^ ddq_r + K_v s with ddq_r = ddq_d + Lambda dq~ and s = dq~ + Lambda q~). m^ is the
inertia estimate: 0 in pd mode, the initial one in fixed mode, the nominal one for an adaptive
controller that has converged. With xi_k = [x^-_k, u_k] this is xi_(k+1) = M xi_k + N y_k,
u_k = e xi_k, and C(z) = e (zI - M)^-1 N maps the encoder position [m] to the force applied
over the same sample's interval [N]: the contract's one sample of computation delay is in C.
With P(z) from that force to the encoder position, the loop gain is L = -C P.
"""
from __future__ import annotations

import math

import numpy as np

from xytable_control.controller_config import ControllerConfig
from xytable_control.kalman import (constant_acceleration_model, constant_velocity_model,
                                    steady_state_gain)


def loop_inertia(cfg: ControllerConfig, axis: int) -> tuple[float, str]:
    """The inertia estimate m^ in the feedback, and what it stands for."""
    nominal = cfg.nominal[axis].mass_kg
    if cfg.mode == 'pd':
        return 0.0, 'pd mode: no inertia estimate'
    if cfg.mode == 'fixed':
        return cfg.initial_fraction * nominal, 'fixed mode: the initial estimate'
    return nominal, 'adaptive, converged to the nominal inertia'


def controller_matrices(cfg: ControllerConfig, axis: int, inertia_kg: float | None = None):
    """(M, N, e) of the controller's linear state space for one axis."""
    masses = cfg.kalman_mass_kg or (cfg.nominal[0].mass_kg, cfg.nominal[1].mass_kg)
    cal = cfg.calibration[axis]
    meas = cal.encoder_scale_m_per_count / math.sqrt(12.0)
    build = constant_acceleration_model if cfg.kalman_model == 'ca' else constant_velocity_model
    model = build(cfg.sample_period_s, masses[axis], cfg.kalman_process_noise, meas)
    gain, _p = steady_state_gain(model)
    a, b, h = model.A, model.B, model.H
    n = a.shape[0]
    lam = cfg.lambda_per_s
    kv = cfg.kv(axis)
    m_hat = loop_inertia(cfg, axis)[0] if inertia_kg is None else inertia_kg
    f = np.zeros(n)
    f[0], f[1] = kv * lam, kv + m_hat * lam
    ailh = a @ (np.eye(n) - np.outer(gain, h))
    big_m = np.zeros((n + 1, n + 1))
    big_m[:n, :n] = ailh
    big_m[:n, n] = b
    big_m[n, :n] = -f @ ailh
    big_m[n, n] = -f @ b
    big_n = np.concatenate([a @ gain, [-(f @ (a @ gain))]])
    e = np.zeros(n + 1)
    e[n] = 1.0
    return big_m, big_n, e


def controller_response(cfg: ControllerConfig, axis: int, freqs_hz, inertia_kg: float | None = None
                        ) -> np.ndarray:
    """C(e^(j w T)) at the frequencies: encoder position [m] -> force [N]."""
    big_m, big_n, e = controller_matrices(cfg, axis, inertia_kg)
    dt = cfg.sample_period_s
    eye = np.eye(big_m.shape[0])
    out = []
    for f in np.asarray(freqs_hz, dtype=float):
        z = np.exp(1j * 2.0 * math.pi * f * dt)
        out.append(e @ np.linalg.solve(z * eye - big_m, big_n))
    return np.asarray(out)


def margins(freqs_hz, loop) -> dict:
    """Crossover (|L| = 1, the first crossing from above), its phase margin, and the modulus
    margin min |1 + L| over the frequencies given (a measured band)."""
    f = np.asarray(freqs_hz, dtype=float)
    l_ = np.asarray(loop)
    mag = np.abs(l_)
    out = {'crossover_hz': None, 'phase_margin_deg': None,
           'modulus_margin': float(np.min(np.abs(1.0 + l_))) if len(l_) else None,
           'modulus_margin_hz': float(f[np.argmin(np.abs(1.0 + l_))]) if len(l_) else None}
    above = mag >= 1.0
    cross = np.nonzero(above[:-1] & ~above[1:])[0]
    if len(cross):
        i = int(cross[0])
        w = (0.0 - math.log(mag[i])) / (math.log(mag[i + 1]) - math.log(mag[i]))
        fc = f[i] + w * (f[i + 1] - f[i])
        phase = np.unwrap(np.angle(l_))
        ph = phase[i] + w * (phase[i + 1] - phase[i])
        pm = math.degrees(ph) % 360.0 - 180.0       # 180 + arg L, arg L in (-360, 0]
        out.update(crossover_hz=float(fc), phase_margin_deg=float(pm))
    return out
