"""The headless closed loop compiled with numba: the speed path of ``run_headless``.

One compiled loop over the two cores' compiled kernels, each beside its reference:
:mod:`xytable_hw_sim.plant_kernels` (the Appendix plant) and
:mod:`xytable_control.compiled_kernels` (Kalman, the law, the adaptation; the controller's
``compiled`` engine). The pure-Python cores stay the reference and the results are
bit-identical to them: tested in ``tests/test_headless_jit.py`` over modes, friction
classes, robustness options, both adaptation gains, both Kalman models, mass mismatch and
sample rates. Everything is packed from the reference objects themselves (the controller's
arrays, the ripple draws of the plant's own generator), so no value is computed twice in two
ways.

Why compiled (``./xytable bench``): the Python loop costs tens of microseconds a sample and
the sweeps of the adaptation study run thousands of closed loops. numba is imported only when
this engine is used; its compiled functions are cached on disk, and the cache of this loop,
which has the kernels compiled into it, is dropped when their sources change
(:func:`xytable_common.numba_cache.drop_stale_cache`: numba itself checks only this file).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from xytable_common.numba_cache import drop_stale_cache
from xytable_control import compiled_kernels as ck
from xytable_control.compiled import CompiledController
from xytable_control.compiled_kernels import adapt, law_step, O_MEASURED, O_POSITION, O_DA
from xytable_hw_sim import plant_kernels
from xytable_hw_sim.plant_kernels import encoder_counts, pack_plant, plant_step


# numba checks only this file: the kernels compiled into the loop are checked here
drop_stale_cache(__file__, [__file__, ck.__file__, plant_kernels.__file__])


@njit(cache=True)
def closed_loop(n, ref, pp, plant_state, draws, ripple_on, plant_da, dt, inp, cal, kx, kn, ka,
                kb, kbu, kl, kmass, law, flags, theta, theta0, gains, lo, hi, force, deferred,
                out, cov_p, cov_p0, cov_idx, cov_nz, out_meas, out_true, out_pred, out_theta,
                out_da, pred0):
    """The loop of ``run_headless``: per sample k the controller update on the encoder counts
    at t_k and the reference at t_(k+1) (``ref[k + 1]``: q_d x, y, dq_d x, y, ddq_d x, y),
    then the plant step with the setpoint applied over [t_k, t_(k+1)). Fills the out_*
    arrays; returns the plant's saturation count."""
    set_x, set_y = 0, 0
    pred_x, pred_y = pred0[0], pred0[1]
    saturations = 0
    counts = np.zeros(2, np.int64)
    record = np.zeros((2, 5))
    for k in range(n):
        encoder_counts(pp, plant_state, counts)
        inp[0] = counts[0]
        inp[1] = counts[1]
        for i in range(6):
            inp[2 + i] = ref[k + 1, i]
        ok = law_step(inp, True, cal, kx, kn, ka, kb, kbu, kl, kmass, law, flags, theta, force,
                      deferred, out)
        adapt(law, flags, theta, theta0, gains, lo, hi, deferred, cov_p, cov_p0, cov_idx,
              cov_nz)
        out_meas[k, 0] = out[0, O_MEASURED]
        out_meas[k, 1] = out[1, O_MEASURED]
        out_true[k, 0] = plant_state[0, 0]
        out_true[k, 1] = plant_state[1, 0]
        out_pred[k, 0] = pred_x
        out_pred[k, 1] = pred_y
        pred_x, pred_y = out[0, O_POSITION], out[1, O_POSITION]
        for i in range(18):
            out_theta[k, i] = theta[i]
        new_x, new_y = (int(out[0, O_DA]), int(out[1, O_DA])) if ok else (0, 0)
        out_da[k, 0] = new_x
        out_da[k, 1] = new_y
        saturations += plant_step(pp, plant_state, draws[k, 0], draws[k, 1], ripple_on, plant_da,
                                  set_x, set_y, dt, record)
        set_x, set_y = new_x, new_y
    return saturations


def run(ctrl: CompiledController, plant, refs, n: int, pred0) -> dict:
    """Run the compiled loop for a compiled controller and an Appendix XYTablePlant (both
    freshly built; the controller's arrays are advanced, the plant is not). Returns the
    per-sample arrays."""
    ks = ctrl.ks
    pp, state = pack_plant(plant)
    draws = np.array(plant.ripple_draws(n)).reshape(n, 2)
    ref = np.array([(*r.position, *r.velocity, *r.acceleration) for r in refs],
                   dtype=np.float64)
    out = {'meas': np.zeros((n, 2)), 'true': np.zeros((n, 2)), 'pred': np.zeros((n, 2)),
           'theta': np.zeros((n, 18)), 'da': np.zeros((n, 2), np.int64)}
    sat = closed_loop(
        n, ref, pp, state, draws, bool(plant.params.ripple_enabled),
        np.array([plant.params.da_min, plant.params.da_max], np.int64),
        float(plant.params.sample_period_s), ks.inp, ks.cal, ks.kx, ks.kn, ks.ka, ks.kb, ks.kbu,
        ks.kl, ks.kmass, ks.law, ks.flags, ks.theta, ks.theta0, ks.gains, ks.lo, ks.hi,
        ks.force, ks.deferred, ks.out, ks.covariance, ks.cov_p0, ks.cov_idx, ks.cov_nz,
        out['meas'], out['true'], out['pred'], out['theta'], out['da'],
        np.array(pred0, dtype=np.float64))
    out['saturations'] = int(sat)
    return out
