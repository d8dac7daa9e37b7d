"""Discrete-time Kalman filter that filters encoder quantization and predicts one sample ahead.

Pure core, no ROS. One filter per axis; the state is predicted with the force that the
controller has already commanded for the coming sample (it is applied over [t_k, t_(k+1))),
so the prediction compensates the one-sample computation delay of the rig (Section 3.2).

Two models are provided:

``cv`` (constant velocity)
    x = [q, dq]; ddq = f / m + w, w white acceleration noise. Friction and any model error
    act as an unmodelled, slowly varying acceleration that the filter can only follow through
    its white-noise assumption: the estimate lags while the trajectory accelerates.
``ca`` (constant acceleration disturbance)
    x = [q, dq, a_d]; ddq = f / m + a_d, with a_d a random walk (white jerk). The disturbance
    state absorbs friction, ripple and inertia error, so the filter follows the trajectory's
    acceleration without lag.

The default is ``ca``: ``cv`` is biased by the friction it does not know and lags the circle's
acceleration, and raising its noise trades the lag for noise without reaching ``ca``. Compare
them in the headless closed loop of the cores:
``xytable_bringup.engine.headless.run_headless({'kalman.model': 'cv', 'kalman.process_noise': 5.0})``.

Inertia of the prediction (``kalman.mass_source``). B = [dt^2/2, dt, 0] / m needs the axis
inertia: the nominal (the default), or the adapted estimate theta_1, theta_2 (kept within
0.25..4 x nominal, so a 0 % start does not divide by zero); the gain does not depend on m.
The ``ca`` disturbance state absorbs most of a wrong mass either way. The nominal is the
default because a prediction that does not depend on the adaptation cannot be destabilised
by it: with leakage on a poorly exciting task (tests/test_adaptation_robustness.py) the
inertia estimates stay near zero and the prediction would run at the 0.25 x nominal floor.
In ``fixed`` mode theta is the nominal and both sources are the same.

The filter runs at its steady-state gain: the model is time invariant, the gain converges in
a few dozen samples, and a constant gain keeps the per-sample cost to a few multiply-adds.
The gain comes from iterating the Riccati difference equation to convergence
(:func:`steady_state_gain`); the tests check it against an independent solution of the
discrete algebraic Riccati equation.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np


@dataclass(frozen=True)
class KalmanModel:
    """x_(k+1) = A x_k + B f_k + w_k,  z_k = H x_k + v_k,  cov(w) = Q, cov(v) = R."""

    name: str
    A: np.ndarray
    B: np.ndarray
    H: np.ndarray
    Q: np.ndarray
    R: float
    mass_kg: float = 1.0      # the inertia B was built with [kg]


def constant_velocity_model(dt_s: float, mass_kg: float, accel_noise_mps2: float,
                            meas_noise_m: float) -> KalmanModel:
    """The ``cv`` model: state [q, dq]; white acceleration noise of std accel_noise_mps2."""
    g = np.array([0.5 * dt_s * dt_s, dt_s])
    return KalmanModel('cv', np.array([[1.0, dt_s], [0.0, 1.0]]), g / mass_kg,
                       np.array([1.0, 0.0]), np.outer(g, g) * accel_noise_mps2 ** 2,
                       meas_noise_m ** 2, mass_kg)


def constant_acceleration_model(dt_s: float, mass_kg: float, jerk_noise_mps3: float,
                                meas_noise_m: float) -> KalmanModel:
    """The ``ca`` model: state [q, dq, a_d]; a_d a random walk driven by white jerk."""
    a = np.array([[1.0, dt_s, 0.5 * dt_s * dt_s], [0.0, 1.0, dt_s], [0.0, 0.0, 1.0]])
    b = np.array([0.5 * dt_s * dt_s, dt_s, 0.0]) / mass_kg
    g = np.array([dt_s ** 3 / 6.0, 0.5 * dt_s * dt_s, dt_s])
    return KalmanModel('ca', a, b, np.array([1.0, 0.0, 0.0]), np.outer(g, g) * jerk_noise_mps3 ** 2,
                       meas_noise_m ** 2, mass_kg)


def steady_state_gain(model: KalmanModel, tol: float = 1e-13, max_iter: int = 200000,
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Iterate the Riccati recursion to the steady state.

    Returns (L, P): the filter (measurement-update) gain L = P H^T (H P H^T + R)^-1 and the
    steady-state *prediction* covariance P, which solves the DARE
    P = A P A^T - A P H^T (H P H^T + R)^-1 H P A^T + Q.
    """
    a, h, q, r = model.A, model.H, model.Q, model.R
    p = q.copy() + np.eye(a.shape[0]) * r
    for _ in range(max_iter):
        s = float(h @ p @ h) + r
        k = p @ h / s
        p_upd = p - np.outer(k, h @ p)
        p_next = a @ p_upd @ a.T + q
        if np.max(np.abs(p_next - p)) <= tol * max(1.0, np.max(np.abs(p))):
            p = p_next
            break
        p = p_next
    else:
        raise RuntimeError(f'Kalman Riccati iteration for model {model.name} did not converge')
    s = float(h @ p @ h) + r
    return p @ h / s, p


class SteadyStateKalman:
    """One axis: correct with an encoder position, predict one sample with a known force."""

    def __init__(self, model: KalmanModel, initial_position_m: float) -> None:
        self.model = model
        self.gain, self.covariance = steady_state_gain(model)
        n = model.A.shape[0]
        self._a = [list(map(float, row)) for row in model.A]
        self._b = [float(v) for v in model.B]             # B for the model's mass
        self._b_unit = [v * model.mass_kg for v in self._b]   # B for 1 kg
        self._mass = model.mass_kg
        self._l = [float(v) for v in self.gain]
        self._n = n
        self.x = [float(initial_position_m)] + [0.0] * (n - 1)   # prediction x_(k|k-1)
        self.innovation = 0.0

    def reset(self, position_m: float) -> None:
        """Restart at rest at a measured position."""
        self.x = [float(position_m)] + [0.0] * (self._n - 1)

    def correct(self, z_m: float) -> None:
        """Measurement update with the encoder position z_k [m] (in place)."""
        x, gain = self.x, self._l
        e = z_m - x[0]
        self.innovation = e
        for i in range(self._n):
            x[i] += gain[i] * e

    def predict(self, force_n: float, mass_kg: float | None = None) -> None:
        """Time update over one sample with the force applied over it [N] (in place).

        ``mass_kg`` replaces the model's inertia in the input matrix (B = B_unit / m); the
        gain does not depend on it.
        """
        x, a = self.x, self._a
        if mass_kg is None or mass_kg == self._mass:
            b = self._b
        else:
            b = [v / mass_kg for v in self._b_unit]
        if self._n == 3:      # the ca model, unrolled (this runs once per axis per sample)
            x0, x1, x2 = x
            r0, r1, r2 = a
            x[0] = r0[0] * x0 + r0[1] * x1 + r0[2] * x2 + b[0] * force_n
            x[1] = r1[0] * x0 + r1[1] * x1 + r1[2] * x2 + b[1] * force_n
            x[2] = r2[0] * x0 + r2[1] * x1 + r2[2] * x2 + b[2] * force_n
        else:
            old = list(x)
            for i, row in enumerate(a):
                x[i] = sum(aij * xj for aij, xj in zip(row, old)) + b[i] * force_n

    def constants(self) -> tuple:
        """(order n, A, B, B for 1 kg, the steady-state gain L, the model's mass): what a
        compiled copy of :meth:`correct` and :meth:`predict` needs."""
        return self._n, self._a, self._b, self._b_unit, self._l, self._mass

    @property
    def position_m(self) -> float:
        """Predicted position [m]."""
        return self.x[0]

    @property
    def velocity_mps(self) -> float:
        """Predicted velocity [m/s]."""
        return self.x[1]


def axis_filters(model: str, dt_s: float, masses_kg, process_noise: float,
                 encoder_scales_m, start_m) -> list[SteadyStateKalman]:
    """One filter per axis: the ``ca`` or ``cv`` model with the axis' mass, the process noise
    and the encoder's quantisation as the measurement noise (std = scale / sqrt(12)), at rest
    at ``start_m`` [m]."""
    build = constant_acceleration_model if model == 'ca' else constant_velocity_model
    return [SteadyStateKalman(build(dt_s, mass, process_noise, scale / math.sqrt(12.0)), start)
            for mass, scale, start in zip(masses_kg, encoder_scales_m, start_m)]
