"""The paper's controller: Kalman prediction + Slotine-Li adaptive extended friction compensation.

Pure core, no ROS. Per sample k the controller (``XYTableController.update``)

1. scales the encoder counts to positions, q_k = off + fac * counts (calibration, SI);
2. corrects each axis' Kalman filter with q_k and predicts q, dq at t_(k+1) with the force
   already commanded for [t_k, t_(k+1));
3. computes, for the reference at t_(k+1), eqs. (5)-(7) per axis::

       q~ = q_d - q,  dq_r = dq_d + Lambda q~,  ddq_r = ddq_d + Lambda dq~,  s = dq~ + Lambda q~
       f  = Y(q, dq, ddq_r) theta^ + K_v s                        (6)
       theta^ <- theta^ + Ts Gamma^-1 Y^T s                        (7), Euler

   with Lambda K_v = omega_c^2 M and K_v = 2 beta_c omega_c M (Section 3.3, M nominal), and Y
   the regressor of Section 2.4 (+ or - parameter set chosen by the sign of the estimated
   velocity, inertia shared);
4. converts f to DA counts, f * K, rounds, and saturates to the converter range.

Modes: ``pd`` (theta^ = 0, Gamma^-1 = 0), ``fixed`` (Gamma^-1 = 0), ``adaptive``. Adaptation
gains: the convergence-time rule of :mod:`adaptation` (``convergence_time_s``).

Robustness options (all off by default): projection of theta^ into bounds, a dead zone on
|s|, and leakage (sigma-modification) towards the initial estimate.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Sequence

from xytable_control.adaptation import (adaptation_gains, axis_indices,
                                        covariance_scales, covariance_start, covariance_step,
                                        initial_estimate, NONZERO, parameter_bounds)
from xytable_control.friction_model import class_mask, friction_index, friction_regressor
from xytable_control.kalman import axis_filters

from xytable_control.controller_config import (ADAPTED_MASS_BAND, ControllerConfig,
                                               MODE_CODES)


@dataclass
class StepOutput:
    """What one controller update produced (SI, plus the DA command)."""

    da: tuple[int, int]
    force_n: tuple[float, float]
    saturated: tuple[bool, bool]
    position_measured_m: tuple[float, float]
    position_estimate_m: tuple[float, float]
    velocity_estimate_mps: tuple[float, float]
    s_mps: tuple[float, float]
    ok: bool = True


@dataclass
class XYTableController:
    """Kalman prediction + Slotine-Li adaptive friction compensation for both axes."""

    cfg: ControllerConfig
    initial_position_m: tuple[float, float] | None = None
    theta: list[float] = field(init=False)
    gains: list[float] = field(init=False)

    def __post_init__(self) -> None:
        self.cfg.validate()
        cfg = self.cfg
        self.theta = initial_estimate(cfg)
        self.theta0 = list(self.theta)
        self.gains = adaptation_gains(cfg)
        self.mask = class_mask(cfg.friction_model)
        self.bounds = parameter_bounds(cfg)
        self._lambda = cfg.lambda_per_s
        self._kv = (cfg.kv(0), cfg.kv(1))
        self._freq = (cfg.nominal[0].periodic_freq_radpm, cfg.nominal[1].periodic_freq_radpm)
        masses = cfg.kalman_mass_kg or (cfg.nominal[0].mass_kg, cfg.nominal[1].mass_kg)
        self._kalman_mass = tuple(masses)
        self._adapted_mass = cfg.kalman_mass_source == 'adapted' and cfg.kalman_mass_kg is None
        self.filters = axis_filters(
            cfg.kalman_model, cfg.sample_period_s, masses, cfg.kalman_process_noise,
            [c.encoder_scale_m_per_count for c in cfg.calibration],
            self.initial_position_m or (0.0, 0.0))
        self._applied_force = [0.0, 0.0]      # force commanded for [t_k, t_(k+1)) [N]
        self._model_friction = [0.0, 0.0]     # kalman_input net: model friction over it [N]
        self._net_input = cfg.kalman_input == 'net'
        self._half_dt = 0.5 * cfg.sample_period_s
        self._switch_reference = cfg.friction_switch == 'reference'
        self._initialised = self.initial_position_m is not None
        self._deferred: list[tuple] = []     # adaptation steps of the last update, not yet run
        self._covariance = cfg.adaptation_gain == 'covariance'
        if self._covariance:         # adaptation.py: Gamma = scale * P, P = R^-1 per axis
            self._cov_scale, self.covariance, self._cov_p0 = covariance_start(cfg, self.gains)
            self._cov_forget = cfg.sample_period_s / cfg.covariance_memory_s
            self._cov_idx = (axis_indices(0), axis_indices(1))    # built once, not per sample

    def retune(self, cfg: ControllerConfig) -> None:
        """Take a configuration that differs from the current one in tunable settings only
        (settings.retuned: gains, adaptation gain and T_a, the robust options), between two
        samples: what derives from them (Lambda, K_v, Gamma^-1, the projection bounds, the
        covariance gain's scale) follows; the estimates, the filters, the covariance and the
        force being applied stay."""
        self.adapt_deferred()
        cfg.validate()
        self.cfg = cfg
        self.gains = adaptation_gains(cfg)
        self.bounds = parameter_bounds(cfg)
        self._lambda = cfg.lambda_per_s
        self._kv = (cfg.kv(0), cfg.kv(1))
        if self._covariance:
            self._cov_scale = covariance_scales(cfg)

    def counts_to_position(self, axis: int, counts: int) -> float:
        """Encoder counts -> position [m] with the controller's calibration."""
        cal = self.cfg.calibration[axis]
        return cal.encoder_offset_m + cal.encoder_scale_m_per_count * counts

    def _prediction_mass(self, axis: int) -> float:
        """The inertia the Kalman prediction uses [kg]: nominal, or the adapted estimate."""
        nominal = self._kalman_mass[axis]
        if not self._adapted_mass:
            return nominal
        lo, hi = ADAPTED_MASS_BAND
        return min(max(self.theta[axis], lo * nominal), hi * nominal)

    def _measure(self, axis: int, counts: int) -> float:
        """Correct an axis' filter with its encoder reading and predict t_(k+1); return z [m]."""
        z = self.counts_to_position(axis, int(counts))
        kf = self.filters[axis]
        if not self._initialised:
            kf.reset(z)
        kf.correct(z)
        kf.predict(self._kalman_force(axis), self._prediction_mass(axis))
        return z

    def _kalman_force(self, axis: int) -> float:
        """The force the prediction takes for [t_k, t_(k+1)) (``kalman_input``)."""
        return self._applied_force[axis] - self._model_friction[axis]

    def adapt_deferred(self) -> None:
        """Run the adaptation steps an ``update(..., defer_adaptation=True)`` left: the node
        calls this once the setpoint is out, so the parameter update is not in the sample's
        latency. Every other method runs them first, so the order of the arithmetic is the
        same as without deferring (the axes' parameters are disjoint)."""
        steps, self._deferred = self._deferred, []
        for args in steps:
            self._adapt(*args)

    def bridge(self, samples: int) -> None:
        """Samples that never arrived: time updates with the force still applied, no measurement.

        The amplifier holds the last setpoint until a new one comes, so each missing instant
        advances the prediction with the force already commanded.
        """
        self.adapt_deferred()
        if not self._initialised:
            return
        for _ in range(samples):
            for axis in (0, 1):
                self.filters[axis].predict(self._kalman_force(axis), self._prediction_mass(axis))

    def observe(self, counts: Sequence[int]) -> None:
        """A sample that arrived but is not acted on (a newer one of the same burst is): the
        filters take its measurement and predict the next instant with the force still
        applied, as for a sample acted on, and nothing is commanded."""
        self.adapt_deferred()
        if not self._initialised:
            return
        for axis in (0, 1):
            self._measure(axis, counts[axis])

    def update(self, counts: Sequence[int], ref_pos: Sequence[float], ref_vel: Sequence[float],
               ref_acc: Sequence[float], adapt: bool = True,
               defer_adaptation: bool = False) -> StepOutput:
        """One sample: encoder counts at t_k, reference at t_(k+1) -> DA setpoint for k+1.

        ``adapt`` False skips the parameter update of this sample (e.g. right after a bridge);
        ``defer_adaptation`` leaves it to :meth:`adapt_deferred`.
        """
        self.adapt_deferred()
        out = self._step(counts, ref_pos, ref_vel, ref_acc, adapt)
        if not defer_adaptation:
            self.adapt_deferred()
        return out

    def _step(self, counts, ref_pos, ref_vel, ref_acc, adapt: bool) -> StepOutput:
        """update() but for the adaptation, which it queues."""
        cfg = self.cfg
        lam = self._lambda
        meas, qs, vs, ss, fs, das, sats = [], [], [], [], [], [], []
        for axis in (0, 1):
            kf = self.filters[axis]
            z = self._measure(axis, counts[axis])
            q, dq = kf.position_m, kf.velocity_mps
            e = ref_pos[axis] - q
            de = ref_vel[axis] - dq
            ddq_r = ref_acc[axis] + lam * de
            s = de + lam * e
            positive, yf = friction_regressor(q, dq, self._freq[axis])
            if self._switch_reference:
                positive = ref_vel[axis] + ref_acc[axis] * self._half_dt >= 0.0
                yf = (1.0 if positive else -1.0,) + yf[1:]
            im, i0 = axis, friction_index(axis, positive)
            th = self.theta
            g = sum(yj * th[i0 + j] for j, yj in enumerate(yf))
            f = ddq_r * th[im] + g + self._kv[axis] * s
            da_real = f * cfg.calibration[axis].da_gain_counts_per_n
            if not math.isfinite(da_real):
                return self._safe_output(meas, axis)
            da = int(math.floor(da_real + 0.5))
            sat = da < cfg.da_min or da > cfg.da_max
            da = min(max(da, cfg.da_min), cfg.da_max)
            if adapt and not (sat and cfg.freeze_on_saturation):
                self._deferred.append((axis, positive, ddq_r, yf, s))
            self._applied_force[axis] = da / cfg.calibration[axis].da_gain_counts_per_n
            self._model_friction[axis] = g if self._net_input else 0.0
            meas.append(z)
            qs.append(q)
            vs.append(dq)
            ss.append(s)
            fs.append(f)
            das.append(da)
            sats.append(sat)
        self._initialised = True
        return StepOutput(tuple(das), tuple(fs), tuple(sats), tuple(meas), tuple(qs), tuple(vs),
                          tuple(ss))

    def _adapt(self, axis: int, positive: bool, ddq_r: float, yf: tuple, s: float) -> None:
        """Euler step of eq. (7) for one axis, with the optional robustness modifications."""
        g = self.gains
        cfg = self.cfg
        if cfg.mode != 'adaptive' or abs(s) < cfg.dead_zone_mps:
            return
        dt = cfg.sample_period_s
        th = self.theta
        sigma = cfg.leakage_per_s
        idx = [axis] + [friction_index(axis, positive) + j for j in range(4)]
        ys = [ddq_r] + list(yf)
        if self._covariance:
            self._adapt_covariance(axis, positive, ys, s)
            for i in idx:            # leakage on the active set, as in the rule's law
                if sigma and g[i] != 0.0:
                    th[i] -= dt * sigma * (th[i] - self.theta0[i])
            idx = self._cov_idx[axis]
        else:
            for i, y in zip(idx, ys):
                if g[i] == 0.0:
                    continue
                th[i] += dt * (g[i] * y * s - sigma * (th[i] - self.theta0[i]))
        if cfg.projection:
            lo, hi = self.bounds
            for i in idx:
                th[i] = min(max(th[i], lo[i]), hi[i])
        if not cfg.direction_dependent:   # the + and - sets are one set
            ip, ineg = friction_index(axis, True), friction_index(axis, False)
            src, dst = (ip, ineg) if positive or self._covariance else (ineg, ip)
            th[dst:dst + 4] = th[src:src + 4]

    def _adapt_covariance(self, axis: int, positive: bool, ys: list, s: float) -> None:
        """theta^ += Ts * scale * P y s over the axis' 9 parameters (adaptation.py)."""
        plus = positive or not self.cfg.direction_dependent    # one set: in the + slots
        y9 = [ys[0]] + (ys[1:] + [0.0] * 4 if plus else [0.0] * 4 + ys[1:])
        step = covariance_step(self.covariance[axis], self._cov_p0[axis], y9,
                               NONZERO[0 if plus else 1], self._cov_forget)
        c = self.cfg.sample_period_s * self._cov_scale[axis] * s
        th = self.theta
        for i, gi in zip(self._cov_idx[axis], step):
            th[i] += c * gi

    def _safe_output(self, meas: list, axis: int) -> StepOutput:
        """Non-finite result: command zero current and report it."""
        self._applied_force = [0.0, 0.0]
        self._model_friction = [0.0, 0.0]
        z = tuple(meas + [math.nan] * (2 - len(meas)))
        nan2 = (math.nan, math.nan)
        return StepOutput((0, 0), (0.0, 0.0), (False, False), z, nan2, nan2, nan2, ok=False)

    def hold(self, counts: Sequence[int] | None = None) -> StepOutput | None:
        """Zero output for this sample (a fault): the next force applied is zero.

        With ``counts`` the filters still take the measurement (and predict with the force
        applied meanwhile), so that the estimate stays in step with the table; the returned
        output then carries the measured and predicted positions.
        """
        self.adapt_deferred()
        out = None
        if counts is not None:
            zs = tuple(self._measure(axis, counts[axis]) for axis in (0, 1))
            self._initialised = True
            f = self.filters
            nan2 = (math.nan, math.nan)
            out = StepOutput((0, 0), (0.0, 0.0), (False, False), zs,
                             (f[0].position_m, f[1].position_m),
                             (f[0].velocity_mps, f[1].velocity_mps), nan2)
        self._applied_force = [0.0, 0.0]
        self._model_friction = [0.0, 0.0]
        return out

    @property
    def mode_code(self) -> int:
        """ControllerState.MODE_* of the configured mode."""
        return MODE_CODES[self.cfg.mode]
