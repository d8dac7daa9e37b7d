"""The bench's per-sample costs of the pure cores, outside any graph: the plant step (the
Appendix model, and with every rig effect on), the Kalman filter, the controller update with
each engine, and the headless closed loop (cores only) in simulated seconds per wall second
at 1 kHz."""
from __future__ import annotations

import time

import numpy as np


def _per_call_us(fn, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n * 1e6


def core_costs() -> dict:
    """Per-sample costs of the cores [us] and the headless RTF at 1 kHz."""
    return {**plant_costs(), **controller_costs(), **headless_costs()}


def _stepping(plant, w: float):
    """A plant step under a slowly varying DA command (w: its phase rate a sample)."""
    k = [0]

    def step():
        k[0] += 1
        plant.step(int(800 * np.sin(w * k[0])), int(300 * np.cos(1.3 * w * k[0])))
    return step


def _sampling(plant, w: float):
    """An emulator sample's plant work (sim_node, Emulator._advance): the step, the end-stop
    check, the encoder's and the truth's CDR, with the packers of the plant's engine."""
    from xytable_hw_sim import conversions
    from xytable_hw_sim.plant import WORKING_AREA_M
    encoder, truth = conversions.packers(plant, 'xytable')
    k = [0]

    def sample():
        k[0] += 1
        rec = plant.step(int(800 * np.sin(w * k[0])), int(300 * np.cos(1.3 * w * k[0])))
        plant.hit_end_stops(WORKING_AREA_M)
        encoder.pack(plant, k[0], k[0] * 1_000_000, 1_000_000, 0)
        truth.pack(plant, rec, k[0], k[0] * 1_000_000)
    return sample


def plant_costs() -> dict:
    """The Appendix plant's step, and with every rig effect on at 1 kHz and 200 Hz [us]; an
    emulator sample's plant work with each engine [us]."""
    from xytable_bringup.engine.headless import plant_for
    from xytable_hw_sim.plant import XYTablePlant
    from xytable_hw_sim.rig_params import RigParams
    from xytable_hw_sim.table2 import table2_axes
    x, y = table2_axes()
    plant = XYTablePlant(RigParams(x, y, 0.001), 1, (0.8, 0.8))
    out = {'emulator_sample_us': _per_call_us(_sampling(plant, 0.01), 20000)}
    try:
        from xytable_hw_sim.fast_plant import CompiledPlant
    except ImportError:                  # no numba: the python engine only
        pass
    else:
        fast = CompiledPlant(RigParams(x, y, 0.001), 1, (0.8, 0.8))
        out.update(plant_step_us_compiled=_per_call_us(_stepping(fast, 0.01), 20000),
                   emulator_sample_us_compiled=_per_call_us(_sampling(fast, 0.01), 20000),
                   emulator_compiled_first_call_s=fast.first_call_s)
    rig = plant_for({'plant': 'rig'}, 0.001, True, 1, (0.8, 0.8))        # every effect on
    rig_200 = plant_for({'plant': 'rig'}, 0.005, True, 1, (0.8, 0.8))
    return {'plant_step_us': _per_call_us(_stepping(plant, 0.01), 20000), **out,
            'plant_step_rig_us_1khz': _per_call_us(_stepping(rig, 0.01), 5000),
            'plant_step_rig_us_200hz': _per_call_us(_stepping(rig_200, 0.05), 2000),
            'plant_substeps_rig_1khz': rig.substeps, 'plant_substeps_rig_200hz': rig_200.substeps}


def controller_costs() -> dict:
    """The Kalman filter (both axes) and the controller update with each engine [us]; the
    adaptive law is the python update less the filters."""
    from xytable_control.compiled import CompiledController
    from xytable_control.controller import XYTableController
    from xytable_control.settings import controller_config_from_params, default_controller_params
    p = default_controller_params()
    p['sample_rate_hz'] = 1000.0
    ctrl = XYTableController(controller_config_from_params(p), (0.8, 0.8))
    fast = CompiledController(controller_config_from_params(p), (0.8, 0.8))
    kf = ctrl.filters[0]

    def kalman():
        kf.correct(0.8)
        kf.predict(1.0)

    def updating(c):
        return lambda: c.update((147833, -22700), (0.8, 0.8), (0.1, -0.1), (0.5, 0.2))
    kalman_us = _per_call_us(kalman, 20000) * 2      # both axes
    update_us = _per_call_us(updating(ctrl), 20000)
    return {'kalman_us': kalman_us, 'controller_update_us': update_us,
            'controller_update_us_compiled': _per_call_us(updating(fast), 20000),
            'controller_compiled_first_call_s': fast.first_call_s,
            'adaptive_law_us': max(0.0, update_us - kalman_us)}


def headless_costs() -> dict:
    """The headless closed loop at 1 kHz, two cycles, with each engine."""
    from xytable_bringup.engine.headless import run_headless
    r = run_headless({}, {'cycles': 2}, sample_rate_hz=1000.0)
    simulated = len(r.cycle) / 1000.0
    t0 = time.perf_counter()
    rj = run_headless({}, {'cycles': 2}, sample_rate_hz=1000.0, engine='numba')
    first_call_s = time.perf_counter() - t0        # numba: compile, or load the cache
    return {'headless_rtf_1khz': simulated / rj.wall_s,
            'headless_rtf_1khz_python': simulated / r.wall_s,
            'headless_us_per_sample_1khz': rj.wall_s / len(rj.cycle) * 1e6,
            'headless_numba_first_call_s': first_call_s}
