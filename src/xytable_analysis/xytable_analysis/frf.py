"""The plant's frequency response from a bag of the FRF experiment (./xytable frf), and the
models it is compared with and fitted to. Pure (numpy, scipy).

Estimator: closed-loop indirect, with the excitation r as the instrument. Each cruise, after
``settle_s`` (the loop settles into the excitation), is tiled into blocks of one multisine
period, N samples. With D the DFT of the encoder position's first difference over a block, U
that of the force applied over each sample's interval (the DA code / K), and R the
excitation's (a block starts anywhere in the period: its own phase):

    P(l) = (sum_b D_b R_b* / |R_b|) / (sum_b U_b R_b* / |R_b|) / (1 - exp(-j 2 pi l / N))

This is the process sensitivity (r -> y) over the input sensitivity (r -> u). Anything
uncorrelated with r averages out: the feedback's reaction to noise, the torque ripple, the
friction's constant part and its periodic part. The difference removes the stroke's ramp,
which would leak into every bin, and the division puts it back. Coherence per line (of the
positions' and of the forces' blocks with the excitation, the lower of the two):
|mean_b X_b|^2 / mean_b |X_b|^2.

P maps the force applied over [t_k, t_(k+1)) to the encoder position at t_k: the zero-order
hold of the DA converter is in it, and so in the models below (exact ZOH discretisation of
the continuous axis). The contract's one sample of computation delay is the controller's
(xytable_control.linear_loop).
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np


@dataclass
class FrfResult:
    """One axis' measured frequency response."""

    axis: str
    freqs_hz: np.ndarray
    response: np.ndarray          # P [m/N], complex
    coherence: np.ndarray
    blocks: int
    sample_period_s: float


def _blocks(cruises, axis: int, n: int, settle: int):
    """The first sample of every measured block: N samples each, tiling every cruise of the
    axis after its first ``settle`` samples (the loop settles into the excitation). A block
    holds one whole period of it, in some phase."""
    out = []
    for a, first, length, _segment in cruises:
        if a != axis:
            continue
        start = first + settle
        while start + n <= first + length:
            out.append(start)
            start += n
    return out


def estimate(position_m: np.ndarray, force_n: np.ndarray, excitation_n: np.ndarray,
             starts: list[int], n: int, lines: list[int], dt: float, axis: str = 'y'
             ) -> FrfResult:
    """The indirect estimate over the blocks ``starts`` (each N samples) at DFT ``lines``.
    Arrays are per sample index; position_m[k] at t_k, force_n[k] over [t_k, t_(k+1))."""
    if not starts:
        raise ValueError(f'axis {axis}: no whole excitation period in any cruise; the '
                         'experiment is too short for its period_s')
    lines = np.asarray(lines)
    d_b, u_b, r_b = [], [], []
    for s in starts:
        d_b.append(np.fft.rfft(position_m[s:s + n] - position_m[s - 1:s + n - 1])[lines])
        u_b.append(np.fft.rfft(force_n[s:s + n])[lines])
        r_b.append(np.fft.rfft(excitation_n[s:s + n])[lines])
    d_b, u_b, r_b = np.asarray(d_b), np.asarray(u_b), np.asarray(r_b)
    # each block in the excitation's own phase: X_b R_b* / |R_b| turns them all alike
    unit = np.conj(r_b) / np.abs(r_b)
    dd, uu = d_b * unit, u_b * unit
    z1 = 1.0 - np.exp(-1j * 2.0 * math.pi * lines / n)
    response = dd.mean(axis=0) / uu.mean(axis=0) / z1
    coh_d = np.abs(dd.mean(axis=0)) ** 2 / np.mean(np.abs(dd) ** 2, axis=0)
    coh_u = np.abs(uu.mean(axis=0)) ** 2 / np.mean(np.abs(uu) ** 2, axis=0)
    return FrfResult(axis, lines / (n * dt), response, np.minimum(coh_d, coh_u), len(starts), dt)


def measure_bag(path: str) -> tuple[list[FrfResult], dict]:
    """Every measured axis of an FRF bag, and the experiment's parameters (from the bag's own
    record of the run: xytable_run.yaml)."""
    from xytable_analysis.bag_io import BagError, load_run
    from xytable_contract.codes import FRF_NODE
    from xytable_control.frf_experiment import excitation
    from xytable_control.identify_settings import frf_from_params
    run = load_run(path)
    params = (run.info.get('parameters') or {}).get(FRF_NODE)
    if not params:
        raise BagError(f'{path}: not a bag of ./xytable frf (no {FRF_NODE} parameters in its '
                       'xytable_run.yaml)')
    cfg = frf_from_params(params)
    forces, cruises = excitation(cfg)
    total = len(forces)
    if len(run.encoder_sample) < total * 0.9 or len(run.state_sample) == 0:
        raise BagError(f'{path}: {len(run.encoder_sample)} encoder samples of the experiment\'s '
                       f'{total}: the run did not complete')
    results = []
    for name in cfg.measure:
        axis = 'xy'.index(name)
        cal = cfg.calibration[axis]
        pos = np.full(total, np.nan)
        idx = run.encoder_sample[run.encoder_sample < total]
        counts = run.encoder_counts[run.encoder_sample < total, axis]
        pos[idx] = cal.encoder_offset_m + cal.encoder_scale_m_per_count * counts
        force = np.zeros(total)
        applied = run.state_sample + 1          # the command from sample k applies from k+1
        keep = applied < total
        force[applied[keep]] = run.da_command[keep, axis] / cal.da_gain_counts_per_n
        exc = np.array([f[axis] for f in forces])
        settle = int(round(cfg.settle_s / cfg.sample_period_s))
        starts = [s for s in _blocks(cruises, axis, cfg.period_samples, settle)
                  if np.all(np.isfinite(pos[s - 1:s + cfg.period_samples]))]
        results.append(estimate(pos, force, exc, starts, cfg.period_samples, cfg.lines(),
                                cfg.sample_period_s, name))
    return results, params


# --------------------------------------------------------------------------------- models
def _zoh(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of dx = A x + B u."""
    from scipy.linalg import expm
    n = a.shape[0]
    big = np.zeros((n + 1, n + 1))
    big[:n, :n], big[:n, n] = a, b
    e = expm(big * dt)
    return e[:n, :n], e[:n, n]


def _discrete_response(a, b, h, dt: float, freqs_hz) -> np.ndarray:
    phi, gam = _zoh(a, b, dt)
    eye = np.eye(a.shape[0])
    return np.array([h @ np.linalg.solve(np.exp(1j * 2 * math.pi * f * dt) * eye - phi, gam)
                     for f in np.asarray(freqs_hz, dtype=float)])


def rigid_response(mass_kg: float, viscous_nspm: float, dt: float, freqs_hz) -> np.ndarray:
    """The sampled rigid axis m ddz = f - a_v dz, force held over each sample -> z at t_k."""
    a = np.array([[0.0, 1.0], [0.0, -viscous_nspm / mass_kg]])
    return _discrete_response(a, np.array([0.0, 1.0 / mass_kg]), np.array([1.0, 0.0]), dt,
                              freqs_hz)


@dataclass(frozen=True)
class TwoMass:
    """The flexible axis: motor side and carriage, spring-damper between (rig_dynamics)."""

    mass_kg: float                 # theta, both together
    motor_fraction: float          # m_m / theta
    resonance_hz: float            # w_r / 2 pi, w_r^2 = k / mu
    damping_ratio: float           # c = 2 zeta w_r mu
    viscous_motor_nspm: float = 0.0
    viscous_carriage_nspm: float = 0.0
    actuator_hz: float = 0.0       # a first-order lag of the force (the current loop); 0: none

    def matrices(self, encoder: str = 'motor'):
        m = self.mass_kg
        mm = self.motor_fraction * m
        mc = m - mm
        mu = mm * mc / m
        w = 2 * math.pi * self.resonance_hz
        k, c = w * w * mu, 2 * self.damping_ratio * w * mu
        a = np.array([[0.0, 1.0, 0.0, 0.0],
                      [-k / mm, -(c + self.viscous_motor_nspm) / mm, k / mm, c / mm],
                      [0.0, 0.0, 0.0, 1.0],
                      [k / mc, c / mc, -k / mc, -(c + self.viscous_carriage_nspm) / mc]])
        b = np.array([0.0, 1.0 / mm, 0.0, 0.0])
        h = np.array([1.0, 0.0, 0.0, 0.0]) if encoder == 'motor' else np.array([0.0, 0.0, 1.0, 0.0])
        if self.actuator_hz > 0:              # the force through a lag: one more state
            wc = 2 * math.pi * self.actuator_hz
            a5 = np.zeros((5, 5))
            a5[:4, :4], a5[:4, 4], a5[4, 4] = a, b, -wc
            return a5, np.array([0, 0, 0, 0, wc]), np.concatenate([h, [0.0]])
        return a, b, h

    def response(self, dt: float, freqs_hz, encoder: str = 'motor') -> np.ndarray:
        return _discrete_response(*self.matrices(encoder), dt, freqs_hz)


def _log_residual(model: np.ndarray, measured: np.ndarray, weight: np.ndarray) -> np.ndarray:
    r = np.log(model / measured)            # log |ratio| + j (phase difference)
    r = r.real + 1j * ((r.imag + math.pi) % (2 * math.pi) - math.pi)
    return np.concatenate([r.real * weight, r.imag * weight])


def fit_rigid(res: FrfResult, min_coherence: float = 0.9) -> dict:
    """Mass and viscous coefficient of the rigid sampled axis, least squares on log P."""
    from scipy.optimize import least_squares
    sel = res.coherence >= min_coherence
    f, p = res.freqs_hz[sel], res.response[sel]
    w = np.sqrt(res.coherence[sel])
    m0 = float(np.median(1.0 / (np.abs(p) * (2 * math.pi * f) ** 2)))

    def resid(x):
        return _log_residual(rigid_response(math.exp(x[0]), math.exp(x[1]), res.sample_period_s,
                                            f), p, w)
    sol = least_squares(resid, [math.log(m0), math.log(max(m0, 1.0))], method='lm')
    return {'mass_kg': math.exp(sol.x[0]), 'viscous_nspm': math.exp(sol.x[1]),
            'rms_log_error': float(np.sqrt(np.mean(sol.fun ** 2)))}


def fit_two_mass(res: FrfResult, min_coherence: float = 0.9, encoder: str = 'motor') -> dict:
    """The flexible axis fitted to the measurement (TwoMass, with an actuator lag)."""
    from scipy.optimize import least_squares
    sel = res.coherence >= min_coherence
    f, p = res.freqs_hz[sel], res.response[sel]
    w = np.sqrt(res.coherence[sel])
    rigid = fit_rigid(res, min_coherence)
    ratio = np.abs(p / rigid_response(rigid['mass_kg'], rigid['viscous_nspm'],
                                      res.sample_period_s, f))
    f_peak = float(f[np.argmax(ratio)])
    dt = res.sample_period_s

    def model(x):
        return TwoMass(math.exp(x[0]), 1.0 / (1.0 + math.exp(-x[1])), math.exp(x[2]),
                       math.exp(x[3]), math.exp(x[4]), math.exp(x[5]), math.exp(x[6]))

    def resid(x):
        return _log_residual(model(x).response(dt, f, encoder), p, w)
    best = None
    for frac in (0.3, 0.5, 0.7):              # the motor share is the least determined
        x0 = [math.log(rigid['mass_kg']), math.log(frac / (1 - frac)), math.log(f_peak),
              math.log(0.1), math.log(0.5 * rigid['viscous_nspm'] + 1e-3),
              math.log(0.5 * rigid['viscous_nspm'] + 1e-3), math.log(0.5 / dt)]
        sol = least_squares(resid, x0, method='trf', max_nfev=4000)
        if best is None or sol.cost < best.cost:
            best = sol
    m = model(best.x)
    return {'mass_kg': m.mass_kg, 'motor_fraction': m.motor_fraction,
            'resonance_hz': m.resonance_hz, 'damping_ratio': m.damping_ratio,
            'viscous_motor_nspm': m.viscous_motor_nspm,
            'viscous_carriage_nspm': m.viscous_carriage_nspm, 'actuator_hz': m.actuator_hz,
            'rms_log_error': float(np.sqrt(np.mean(best.fun ** 2))), 'model': m}


def compare(res: FrfResult, model: np.ndarray, min_coherence: float = 0.9,
            band_hz: tuple[float, float] = (2.0, 40.0)) -> dict:
    """Worst magnitude [dB] and phase [deg] deviation of the measurement from a model over
    the lines in the band whose coherence is at least ``min_coherence``."""
    sel = (res.coherence >= min_coherence) & (res.freqs_hz >= band_hz[0]) & \
        (res.freqs_hz <= band_hz[1])
    ratio = res.response[sel] / model[sel]
    phase = np.degrees((np.angle(ratio) + math.pi) % (2 * math.pi) - math.pi)
    in_band = (res.freqs_hz >= band_hz[0]) & (res.freqs_hz <= band_hz[1])
    return {'lines': int(sel.sum()), 'lines_in_band': int(in_band.sum()),
            'max_db': float(np.max(np.abs(20 * np.log10(np.abs(ratio))))) if sel.any() else None,
            'max_deg': float(np.max(np.abs(phase))) if sel.any() else None,
            'band_hz': list(band_hz), 'min_coherence': min_coherence}
