"""Closed loop of the pure cores (plant, trajectory, controller) without ROS.

Same timing contract as the node graph: the setpoint computed from encoder sample k is
applied over [t_(k+1), t_(k+2)). Used by the closed-loop core tests and the benchmark; the ROS
graph (``./xytable run``) is the product.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import time

import numpy as np
from xytable_control.controller import XYTableController
from xytable_control.settings import (controller_config_from_params, default_controller_params,
                                      default_trajectory_params, trajectory_params_from_params)
from xytable_control.trajectory import reference_at, start_position, total_samples
from xytable_contract.codes import REFERENCE_PATH as PHASE_PATH
from xytable_hw_sim.params import REST_POSITION_M
from xytable_hw_sim.plant import XYTablePlant
from xytable_hw_sim.rig_params import RigParams
from xytable_hw_sim.table2 import table2_axes
from xytable_contract.codes import DEFAULT_SAMPLE_RATE_HZ
from xytable_contract.params import sample_period_s


@dataclass
class HeadlessResult:
    """Per-sample arrays of a headless run (SI)."""

    cycle: np.ndarray          # reference cycle per sample (0 outside the path)
    phase: np.ndarray
    error_meas_m: np.ndarray   # (N, 2) q_d(t_k) - encoder position
    error_true_m: np.ndarray   # (N, 2) q_d(t_k) - true position
    theta: np.ndarray          # (N, 18)
    da: np.ndarray             # (N, 2)
    prediction_error_m: np.ndarray  # (N, 2) Kalman prediction of t_k - true position at t_k
    wall_s: float

    def cycle_stats(self, truth: bool = True) -> list[dict]:
        """Max and RMS error per path cycle and axis [mm]."""
        err = self.error_true_m if truth else self.error_meas_m
        out = []
        for c in sorted(set(int(v) for v in self.cycle[self.phase == PHASE_PATH])):
            sel = (self.cycle == c) & (self.phase == PHASE_PATH)
            e = err[sel] * 1e3
            out.append({'cycle': c, 'x_max_mm': float(np.abs(e[:, 0]).max()),
                        'x_rms_mm': float(np.sqrt(np.mean(e[:, 0] ** 2))),
                        'y_max_mm': float(np.abs(e[:, 1]).max()),
                        'y_rms_mm': float(np.sqrt(np.mean(e[:, 1] ** 2)))})
        return out


ENGINES = ('python', 'numba')


def run_headless(controller_overrides: dict | None = None, trajectory_overrides: dict | None = None,
                 seed: int = 1, ripple: bool = True, sample_rate_hz: float = DEFAULT_SAMPLE_RATE_HZ,
                 plant_overrides: dict | None = None, engine: str = 'python') -> HeadlessResult:
    """Run the cores in closed loop; overrides use the nodes' dotted parameter names
    (``plant_overrides`` the emulator's ``plant.`` ones without the prefix: ``x.mass_kg``;
    ``da_min`` / ``da_max`` the converter's range).

    ``engine``: ``python`` runs the reference cores; ``numba`` the compiled copy of the same
    loop (:mod:`headless_jit`), bit-identical to it and about two orders of magnitude faster.
    """
    if engine not in ENGINES:
        raise ValueError(f'engine = {engine!r}; allowed: {" | ".join(ENGINES)}')
    cp = default_controller_params()
    cp.update(controller_overrides or {})
    cp['sample_rate_hz'] = sample_rate_hz
    tp_flat = default_trajectory_params()
    tp_flat.update(trajectory_overrides or {})
    cfg = controller_config_from_params(cp)
    traj = trajectory_params_from_params(tp_flat)
    dt = sample_period_s(sample_rate_hz)
    plant = plant_for(plant_overrides, dt, ripple, seed, start_position(traj))
    n = total_samples(traj, dt)
    refs = [reference_at(traj, k * dt) for k in range(n + 1)]
    if engine == 'numba':
        if not plant.params.appendix:
            raise ValueError('engine numba mirrors the Appendix plant only; the real rig\'s '
                             'effects (rig.*, a named plant) need engine: python')
        return _run_compiled(cfg, plant, refs, n, start_position(traj))
    return _run_python(XYTableController(cfg), plant, refs, n, start_position(traj))


def plant_for(plant_overrides: dict | None, dt: float, ripple: bool, seed: int, start) -> XYTablePlant:
    """The emulator's plant with Table 2 and the overrides: ``x.mass_kg`` (the ``plant.``
    parameters without the prefix), ``da_min`` / ``da_max`` (the converter's range), and the
    real rig's effects as the emulator's ``rig.`` parameters (``rig.y.resonance_hz``, or a
    named plant's whole set: ``plant: rig``)."""
    from xytable_hw_sim.params import validate
    from xytable_hw_sim.plants import named_plant
    from xytable_hw_sim.params import packaged_defaults
    p = packaged_defaults()
    p.update(sample_rate_hz=1.0 / dt, ripple_enabled=ripple)
    for key, value in (plant_overrides or {}).items():
        if key == 'plant':
            p.update(named_plant(str(value)))
        elif key in ('da_min', 'da_max'):
            p[key] = int(value)
        elif key.startswith('rig.'):
            p[key] = value
        else:
            p[f'plant.{key}'] = float(value)
    rig, _init, _travel = validate(p)
    return XYTablePlant(rig, seed, start)


def _run_python(ctrl, plant, refs, n: int, pred) -> HeadlessResult:
    """The reference loop: the pure cores, sample by sample."""
    rows = []                   # per sample: cycle, phase, meas x/y, true x/y, pred x/y
    thetas = []
    das = []
    setpoint_now = (0, 0)       # applied over [t_k, t_(k+1))
    update, step, counts_of = ctrl.update, plant.step, plant.encoder_counts
    t0 = time.perf_counter()
    for k in range(n):
        r, r1 = refs[k], refs[k + 1]
        out = update(counts_of(), r1.position, r1.velocity, r1.acceleration)
        tx, ty = plant.position_m
        rows.append((r.cycle, r.phase, *out.position_measured_m, tx, ty, *pred))
        pred = out.position_estimate_m
        thetas.append(list(ctrl.theta))
        das.append(out.da)
        step(*setpoint_now)
        setpoint_now = out.da
    wall = time.perf_counter() - t0
    a = np.asarray(rows, dtype=float)
    ref_pos = np.asarray([refs[k].position for k in range(n)])
    cyc, ph = a[:, 0].astype(int), a[:, 1].astype(int)
    em = ref_pos - a[:, 2:4]
    et = ref_pos - a[:, 4:6]
    pe = a[:, 6:8] - a[:, 4:6]
    return HeadlessResult(cyc, ph, em, et, np.asarray(thetas), np.asarray(das, dtype=int), pe, wall)


def _run_compiled(cfg, plant, refs, n: int, pred) -> HeadlessResult:
    import copy
    from xytable_bringup.engine import headless_jit
    from xytable_control.compiled import CompiledController
    # compile (or load the cache) first, on copies: the run draws from the plant's generator
    headless_jit.run(CompiledController(cfg), copy.deepcopy(plant), refs[:3], 2, pred)
    t0 = time.perf_counter()
    out = headless_jit.run(CompiledController(cfg), plant, refs, n, pred)
    wall = time.perf_counter() - t0
    ref_pos = np.asarray([refs[k].position for k in range(n)])
    cyc = np.asarray([refs[k].cycle for k in range(n)], dtype=int)
    ph = np.asarray([refs[k].phase for k in range(n)], dtype=int)
    return HeadlessResult(cyc, ph, ref_pos - out['meas'], ref_pos - out['true'], out['theta'],
                          out['da'], out['pred'] - out['true'], wall)


@dataclass
class HeadlessIdentification:
    """Per-sample arrays of a headless identification experiment (SI)."""

    position_m: np.ndarray       # (N, 2) encoder position at t_k
    force_n: np.ndarray          # (N, 2) force commanded over [t_k, t_(k+1)) (NaN at k = 0)
    phase: np.ndarray            # (N,) experiment phase (identification.PHASE_*)
    true_position_m: np.ndarray  # (N, 2) the plant's position at t_k
    sample_period_s: float


def identify_headless(identify_overrides: dict | None = None, seed: int = 1,
                      plant_overrides: dict | None = None, ripple: bool = True) -> HeadlessIdentification:
    """The identification experiment on the pure plant, same timing contract as the graph
    (the command computed from sample k is applied over [t_(k+1), t_(k+2)))."""
    from xytable_control.identification import IdentificationCore
    from xytable_control.identify_settings import default_identify_params, experiment_from_params
    params = default_identify_params()
    params.update(identify_overrides or {})
    cfg = experiment_from_params(params)
    axes = dict(zip('xy', table2_axes()))
    for key, value in (plant_overrides or {}).items():
        axis, _, name = key.partition('.')
        axes[axis] = dataclasses.replace(axes[axis], **{name: float(value)})
    plant = XYTablePlant(RigParams(axes['x'], axes['y'], cfg.sample_period_s,
                                   ripple_enabled=ripple), seed,
                         REST_POSITION_M)
    core = IdentificationCore(cfg)
    n = core.total
    q, tq = np.zeros((n, 2)), np.zeros((n, 2))
    force = np.full((n + 1, 2), np.nan)
    phase = np.zeros(n, dtype=int)
    gains = [c.da_gain_counts_per_n for c in cfg.calibration]
    applied = (0, 0)
    for k in range(n):
        out = core.update(k, plant.encoder_counts())
        q[k], tq[k], phase[k] = out.position_m, plant.position_m, out.phase
        force[k + 1] = (out.da[0] / gains[0], out.da[1] / gains[1])
        plant.step(*applied)
        applied = out.da
    return HeadlessIdentification(q, force[:n], phase, tq, cfg.sample_period_s)
