"""The compiled engine's nominal sample (:mod:`sample_kernel`) with what it reads: the
reference of the coming samples in a ring, the safety limits and the setpoint's CDR (pure: no
rclpy; needs numba)."""
from __future__ import annotations

import time

import numpy as np

from xytable_common.numba_cache import entry_point
from xytable_control import sample_kernel as sk
from xytable_control.compiled_kernels import O_DA, O_MEASURED, O_VELOCITY
from xytable_control.conversions import ControllerStatePacker, SetpointPacker
from xytable_control.safety import MotionSafety


def ring_size(horizon_samples: int) -> int:
    """Slots of the reference ring: a power of two over four horizons (the trajectory streams
    one horizon ahead of the encoder, in chunks), at least 4096."""
    return 1 << max(12, (4 * int(horizon_samples)).bit_length())


class NominalPath:
    """The arrays of :func:`sample_kernel.nominal_sample` beside a CompiledController; the
    node calls :meth:`run` for an encoder sample's CDR and publishes ``setpoint_cdr()``."""

    def __init__(self, core, frame_id: str, horizon_samples: int) -> None:
        self._core = core
        self.ring = np.full((ring_size(horizon_samples), sk.RING_COLS), -1.0)   # -1: empty
        packer = SetpointPacker(frame_id)
        self.setpoint = np.frombuffer(packer.pack(0, 0, 0, 0, 0), np.uint8).copy()
        self.sp_off = np.array(packer.offsets[2:4], np.int64)      # sample, x_da
        states = ControllerStatePacker(frame_id, core.cfg.friction_model)
        self.state = np.frombuffer(states.pack(0, 0, core.mode_code, 0,
                                               core.cfg.direction_dependent, None, None,
                                               [0.0] * 18), np.uint8).copy()
        off = states.offsets     # sec, nanosec, sample, mode, status, dd, 14, da, sat, 18, ...
        self.state_off = np.array([off[0], off[1], off[2], off[6], off[20], off[22], off[24],
                                   off[42], off[43]], np.int64)
        self.values = np.zeros(sk.STATE_VALUES)
        self.res = np.zeros(sk.RES_SIZE, np.int64)
        self.safety = np.zeros(sk.SAFETY_SIZE)
        self._safety_of: MotionSafety | None = None
        self._allowed_until = None
        self._kernel, self._state_kernel = sk.nominal_sample, sk.nominal_state
        self._law_of = self._flags_of = None     # the arrays the kernel's types were checked on
        t0 = time.perf_counter()     # both kernels compiled (or loaded) now, not in a sample
        self.run(b'', -1, 1, MotionSafety((0.0, 0.0), (-1.0, -1.0), (1.0, 1.0)))
        self._state_cdr(core.ks.copy(), self.res.copy(), self.state.copy(), self.values.copy())
        self._state_kernel = entry_point(sk.nominal_state)     # its types are the node's
        self.first_call_s = time.perf_counter() - t0

    def add_reference(self, samples, last: int) -> None:
        """A decoded chunk (conversions.decode_reference_chunk's samples); those not after
        ``last`` (acted on) or a ring beyond it are left out (the general path has them)."""
        k = samples['sample'].astype(np.int64)
        keep = (k > last) & (k <= last + len(self.ring))
        if not keep.any():
            return
        rows = np.empty((int(keep.sum()), sk.RING_COLS))
        rows[:, 0] = k[keep]
        rows[:, 2:4] = samples['position'][keep]
        rows[:, 4:6] = samples['velocity'][keep]
        rows[:, 6:8] = samples['acceleration'][keep]
        rows[:, 1] = np.isfinite(rows[:, 2:8]).all(axis=1)
        rows[:, 8] = samples['phase'][keep]
        rows[:, 9] = samples['cycle'][keep]
        self.ring[k[keep] % len(self.ring)] = rows

    def _load_safety(self, safety: MotionSafety) -> None:
        self.safety[:] = (*safety.following_error_m, *safety.travel_min_m, *safety.travel_max_m,
                          float(safety.allowed_until), *safety.allowed_min, *safety.allowed_max)
        self._safety_of, self._allowed_until = safety, safety.allowed_until

    def run(self, raw: bytes, last: int, period_ns: int, safety: MotionSafety) -> int:
        """The kernel on one encoder sample's CDR: STEPPED, NON_FINITE or NOT_NOMINAL
        (sample_kernel); ``res`` holds the sample's fields once it is not NOT_NOMINAL."""
        if safety is not self._safety_of or safety.allowed_until != self._allowed_until:
            self._load_safety(safety)        # retuned (a new object) or a re-entry's return
        ks = self._core.ks
        if ks.law is not self._law_of or ks.flags is not self._flags_of:
            # new arrays (a retune): the dispatcher checks their types once
            self._law_of, self._flags_of = ks.law, ks.flags
            self._arrays = (self.ring, self.safety, self.setpoint, self.sp_off, self.res, ks.inp,
                            ks.cal, ks.kx, ks.kn, ks.ka, ks.kb, ks.kbu, ks.kl, ks.kmass, ks.law,
                            ks.flags, ks.theta, ks.force, ks.deferred, ks.out)
            code = sk.nominal_sample(raw, last, period_ns, *self._arrays)
            self._kernel = entry_point(sk.nominal_sample)
            self._state_kernel = sk.nominal_state          # and the state's on its next call
            return code
        return self._kernel(raw, last, period_ns, *self._arrays)

    def setpoint_cdr(self) -> bytes:
        """The setpoint the last STEPPED run wrote."""
        return self.setpoint.tobytes()

    def state_cdr(self) -> tuple[bytes, bool]:
        """After a STEPPED run and its setpoint: the adaptation, then (the sample's
        ControllerState CDR, saturated on an axis)."""
        saturated = self._state_cdr(self._core.ks, self.res, self.state, self.values)
        if self._state_kernel is sk.nominal_state:       # types checked on new arrays
            self._state_kernel = entry_point(sk.nominal_state)
        return self.state.tobytes(), saturated != 0

    def _state_cdr(self, ks, res, state, values) -> int:
        return self._state_kernel(res, self.ring, state, self.state_off, values,
                                  values.view(np.uint8), ks.law, ks.flags, ks.theta, ks.theta0,
                                  ks.gains, ks.lo, ks.hi, ks.deferred, ks.covariance, ks.cov_p0,
                                  ks.cov_idx, ks.cov_nz, ks.out)

    def standard_values(self) -> tuple:
        """(measured position [m], velocity estimate [m/s], DA) per axis of the last run."""
        (x, y) = self._core.ks.out.tolist()
        return ((x[O_MEASURED], y[O_MEASURED]), (x[O_VELOCITY], y[O_VELOCITY]),
                (int(x[O_DA]), int(y[O_DA])))
