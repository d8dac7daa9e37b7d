"""The controller's ``compiled`` engine: :class:`CompiledController`, the reference controller
with its per-sample arithmetic in the numba kernels of :mod:`compiled_kernels`.

It is an :class:`~xytable_control.controller.XYTableController` (same construction, same
constants, same methods and outputs) whose state lives in arrays: ``theta`` (18), the Kalman
states, the forces being applied, the covariance gain and the queued adaptation. Its results
are bit-identical to the reference's; ``tests/test_compiled_controller.py`` holds that per
method, and the graph test holds it for whole bags.

``engine`` is a node parameter (``python | compiled``); :func:`make_controller` builds either.
numba compiles the kernels once and caches them on disk; the first call's cost (compile or
cache load) is paid in the constructor, measured and reported (``first_call_s``), never in a
sample.
"""
from __future__ import annotations

import importlib.util
import math
import time

import numpy as np

from xytable_control.adaptation import axis_indices, COVARIANCE_BOUND, NONZERO
from xytable_control.controller import StepOutput, XYTableController
from xytable_control.controller_config import ADAPTED_MASS_BAND, ControllerConfig

ENGINES = ('python', 'compiled')
# what the compiled nominal sample did with a sample (sample_kernel.nominal_sample)
NOT_NOMINAL, STEPPED, NON_FINITE = 0, 1, 2


def numba_available() -> bool:
    """Whether numba can be imported here (the compiled engine needs it)."""
    return importlib.util.find_spec('numba') is not None


def default_engine() -> str:
    """``compiled`` where numba is present, else ``python``."""
    return 'compiled' if numba_available() else 'python'


def make_controller(cfg: ControllerConfig, engine: str) -> XYTableController:
    """The controller of an engine; ValueError naming the choice and the fix."""
    if engine == 'python':
        return XYTableController(cfg)
    if engine != 'compiled':
        raise ValueError(f'engine = {engine!r}; allowed: {" | ".join(ENGINES)}')
    if not numba_available():
        raise ValueError('engine = compiled needs numba, which is not installed here; '
                         'set engine: python (the reference, bit-identical and slower)')
    return CompiledController(cfg)


class _FilterView:
    """One axis' Kalman state in the compiled controller's arrays (what the node reads of a
    SteadyStateKalman: the predicted position and velocity)."""

    def __init__(self, kx: np.ndarray, axis: int, n: int) -> None:
        self._kx, self._axis, self._n = kx, axis, n

    @property
    def x(self) -> list[float]:
        return [float(v) for v in self._kx[self._axis, :self._n]]

    @property
    def position_m(self) -> float:
        return float(self._kx[self._axis, 0])

    @property
    def velocity_mps(self) -> float:
        return float(self._kx[self._axis, 1])


class KernelState:
    """The arrays of one compiled controller, with the kernels as methods (the headless
    engine drives these directly: no StepOutput per sample)."""

    ARRAYS = ('cal', 'kx', 'kn', 'ka', 'kb', 'kbu', 'kl', 'kmass', 'law', 'flags', 'theta',
              'theta0', 'gains', 'lo', 'hi', 'force', 'deferred', 'out', 'inp', 'covariance',
              'cov_p0', 'cov_idx', 'cov_nz')

    def __init__(self, **arrays: np.ndarray) -> None:
        from xytable_control import compiled_kernels
        self.k = compiled_kernels
        for name in self.ARRAYS:
            setattr(self, name, arrays[name])

    def copy(self) -> 'KernelState':
        """A copy with its own arrays."""
        return KernelState(**{name: getattr(self, name).copy() for name in self.ARRAYS})

    def law_step(self, adapt: bool) -> bool:
        """The law on ``inp`` (counts, reference at t_(k+1)); fills ``out``."""
        return self.k.law_step(self.inp, adapt, self.cal, self.kx, self.kn, self.ka, self.kb,
                               self.kbu, self.kl, self.kmass, self.law, self.flags, self.theta,
                               self.force, self.deferred, self.out)

    def adapt(self) -> None:
        """The queued adaptation steps."""
        self.k.adapt(self.law, self.flags, self.theta, self.theta0, self.gains, self.lo,
                     self.hi, self.deferred, self.covariance, self.cov_p0, self.cov_idx,
                     self.cov_nz)

    def bridge(self, samples: int) -> None:
        """Time updates for samples that never arrived."""
        self.k.bridge(samples, self.kx, self.kn, self.ka, self.kb, self.kbu, self.kmass,
                      self.law, self.flags, self.theta, self.force)

    def measure_axis(self, axis: int, counts: float) -> float:
        """Kalman correct and predict of one axis; z [m]."""
        return self.k.measure_axis(axis, counts, self.cal, self.kx, self.kn, self.ka, self.kb,
                                   self.kbu, self.kl, self.kmass, self.law, self.flags,
                                   self.theta, self.force)

    def first_call(self) -> float:
        """Call every kernel once on a copy (numba compiles or loads its cache); seconds."""
        t0 = time.perf_counter()
        scratch = self.copy()
        scratch.law_step(True)
        scratch.adapt()
        scratch.bridge(1)
        scratch.measure_axis(0, 0.0)
        return time.perf_counter() - t0


class CompiledController(XYTableController):
    """XYTableController with the kernels of :mod:`compiled_kernels` on its sample path."""

    def __post_init__(self) -> None:
        super().__post_init__()
        from xytable_control import compiled_kernels as k
        initialised = self._initialised
        a = {'cal': np.array([[c.encoder_offset_m, c.encoder_scale_m_per_count,
                               c.da_gain_counts_per_n] for c in self.cfg.calibration],
                             dtype=np.float64)}
        for name, shape in (('ka', (2, 3, 3)), ('kb', (2, 3)), ('kbu', (2, 3)), ('kl', (2, 3)),
                            ('kx', (2, 3)), ('kmass', (2,))):
            a[name] = np.zeros(shape)
        a['kn'] = np.zeros(2, np.int64)
        for axis, kf in enumerate(self.filters):
            nk, ka, kb, kbu, gain, mass = kf.constants()
            a['kn'][axis] = nk
            a['ka'][axis, :nk, :nk] = np.array(ka)
            a['kb'][axis, :nk] = kb
            a['kbu'][axis, :nk] = kbu
            a['kl'][axis, :nk] = gain
            a['kx'][axis, :nk] = kf.x
            a['kmass'][axis] = mass
        a['theta'] = np.array(self.theta, dtype=np.float64)
        a['theta0'] = np.array(self.theta0, dtype=np.float64)
        a['force'] = np.zeros(k.FORCE_SIZE)
        a['force'][4] = 1.0 if initialised else 0.0
        a['deferred'] = np.zeros((2, k.DEFERRED_SIZE))
        a['out'] = np.zeros((2, k.OUT_SIZE))
        a['inp'] = np.zeros(k.INPUT_SIZE)
        a['cov_idx'] = np.array([axis_indices(0), axis_indices(1)], np.int64)
        a['cov_nz'] = np.array(NONZERO, np.int64)
        if self._covariance:
            a['covariance'] = np.array(self.covariance, dtype=np.float64)
            a['cov_p0'] = np.array(self._cov_p0, dtype=np.float64)
        else:
            a['covariance'], a['cov_p0'] = np.zeros((2, 9, 9)), np.zeros((2, 9))
        a.update(self._tunables(k))
        self.ks = KernelState(**a)
        self._queued = False             # an adaptation step may be in ks.deferred
        # what readers of the reference find on it, now views of the arrays
        self.theta, self.theta0, self.covariance = a['theta'], a['theta0'], a['covariance']
        self.filters = [_FilterView(a['kx'], axis, int(a['kn'][axis])) for axis in (0, 1)]
        self.first_call_s = self.ks.first_call()

    def _tunables(self, k) -> dict:
        """The law's constants, switches, gains and bounds as arrays (again after a retune)."""
        cfg = self.cfg
        law = np.zeros(k.LAW_SIZE)
        law[k.L_LAMBDA] = self._lambda
        law[k.L_KV:k.L_KV + 2] = self._kv
        law[k.L_FREQ:k.L_FREQ + 2] = self._freq
        law[k.L_KALMAN_MASS:k.L_KALMAN_MASS + 2] = self._kalman_mass
        law[k.L_BAND_LO], law[k.L_BAND_HI] = ADAPTED_MASS_BAND
        law[k.L_HALF_DT] = self._half_dt
        law[k.L_DT] = cfg.sample_period_s
        law[k.L_DEAD_ZONE] = cfg.dead_zone_mps
        law[k.L_LEAKAGE] = cfg.leakage_per_s
        law[k.L_BOUND] = COVARIANCE_BOUND
        if self._covariance:
            law[k.L_FORGET] = self._cov_forget
            law[k.L_COV_SCALE:k.L_COV_SCALE + 2] = self._cov_scale
        law[k.L_DA_MIN], law[k.L_DA_MAX] = cfg.da_min, cfg.da_max
        flags = np.zeros(k.FLAGS_SIZE, np.int64)
        for index, on in ((k.F_ADAPTED_MASS, self._adapted_mass),
                          (k.F_ADAPTIVE, cfg.mode == 'adaptive'),
                          (k.F_PROJECTION, cfg.projection),
                          (k.F_DIRECTION_DEPENDENT, cfg.direction_dependent),
                          (k.F_FREEZE_ON_SATURATION, cfg.freeze_on_saturation),
                          (k.F_NET_INPUT, self._net_input),
                          (k.F_SWITCH_REFERENCE, self._switch_reference),
                          (k.F_COVARIANCE, self._covariance)):
            flags[index] = 1 if on else 0
        lo, hi = self.bounds
        return {'law': law, 'flags': flags, 'gains': np.array(self.gains, dtype=np.float64),
                'lo': np.array(lo, dtype=np.float64), 'hi': np.array(hi, dtype=np.float64)}

    # -- the reference's methods, on the arrays ------------------------------------------
    def retune(self, cfg: ControllerConfig) -> None:
        super().retune(cfg)              # runs adapt_deferred first, then the derived values
        for name, value in self._tunables(self.ks.k).items():
            setattr(self.ks, name, value)

    def adapt_deferred(self) -> None:
        if self._queued:                 # the kernel's call costs more than a check here
            self._queued = False
            self.ks.adapt()

    def bridge(self, samples: int) -> None:
        self.adapt_deferred()
        self.ks.bridge(int(samples))

    def _measure(self, axis: int, counts: int) -> float:
        return self.ks.measure_axis(axis, float(int(counts)))

    def _step(self, counts, ref_pos, ref_vel, ref_acc, adapt: bool) -> StepOutput:
        inp = self.ks.inp
        inp[0], inp[1] = int(counts[0]), int(counts[1])
        inp[2], inp[3] = ref_pos
        inp[4], inp[5] = ref_vel
        inp[6], inp[7] = ref_acc
        return self.kernel_output(self.ks.law_step(bool(adapt)))

    def kernel_output(self, ok: bool) -> StepOutput:
        """The StepOutput of the law_step just run (here or in the nominal sample's kernel:
        sample_kernel.py), its adaptation queued."""
        self._queued = True              # (a step the kernel did not queue is skipped there)
        (dx, fx, sx, mx, qx, vx, ex), (dy, fy, sy, my, qy, vy, ey) = self.ks.out.tolist()
        if not ok:
            return StepOutput((0, 0), (0.0, 0.0), (False, False), (mx, my), (qx, qy),
                              (vx, vy), (ex, ey), ok=False)
        return StepOutput((int(dx), int(dy)), (fx, fy), (sx != 0.0, sy != 0.0), (mx, my),
                          (qx, qy), (vx, vy), (ex, ey))

    def hold(self, counts=None) -> StepOutput | None:
        self.adapt_deferred()
        out = None
        force, kx = self.ks.force, self.ks.kx
        if counts is not None:
            zs = tuple(self._measure(axis, counts[axis]) for axis in (0, 1))
            self._initialised = True
            nan2 = (math.nan, math.nan)
            out = StepOutput((0, 0), (0.0, 0.0), (False, False), zs,
                             (float(kx[0, 0]), float(kx[1, 0])),
                             (float(kx[0, 1]), float(kx[1, 1])), nan2)
        force[:4] = 0.0
        return out

    @property
    def _initialised(self) -> bool:
        """The reference's flag, kept in the kernels' force array once it exists."""
        ks = self.__dict__.get('ks')
        return self.__dict__['_initialised_before'] if ks is None else ks.force[4] != 0.0

    @_initialised.setter
    def _initialised(self, value: bool) -> None:
        ks = self.__dict__.get('ks')
        if ks is None:                   # XYTableController.__post_init__, before the arrays
            self.__dict__['_initialised_before'] = bool(value)
        else:
            ks.force[4] = 1.0 if value else 0.0
