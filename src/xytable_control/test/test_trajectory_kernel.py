"""The compiled reference (trajectory_kernel.reference_rows) against trajectory.reference_at:
every sample of whole runs, bit for bit, over rates and trajectory constants (the run-in, the
cycles' boundaries, the run-out and the holds)."""
import math

import numpy as np
import pytest

from xytable_control.compiled import numba_available
from xytable_control.trajectory import reference_at, total_samples, TrajectoryParams

pytestmark = pytest.mark.skipif(not numba_available(), reason='numba is not installed')

CASES = [
    (TrajectoryParams(), 1000.0),
    (TrajectoryParams(), 200.0),
    (TrajectoryParams(cycles=2), 2000.0),
    (TrajectoryParams(psi0_rad=math.pi / 3, radius_m=0.15, omega_rad_s=3.0, cycle_s=2.1,
                      cycles=3, run_in_s=0.37, start_hold_s=0.0, end_hold_s=0.1), 997.0),
    (TrajectoryParams(psi0_rad=0.0, center_x_m=0.55, center_y_m=1.1, run_in_s=0.05,
                      cycles=1), 333.0),
]


@pytest.mark.parametrize('params,rate', CASES)
def test_every_sample_is_reference_at_bit_for_bit(params, rate):
    from xytable_control.trajectory_kernel import pack_params, reference_rows
    dt = 1.0 / rate
    n = total_samples(params, dt)
    pos, vel, acc = np.empty((n, 2)), np.empty((n, 2)), np.empty((n, 2))
    phase, cycle = np.empty(n, np.int64), np.empty(n, np.int64)
    first = 0
    while first < n:            # in chunks, as the node asks for them
        last = min(first + 137, n)
        s = slice(first, last)
        reference_rows(pack_params(params), first, dt, pos[s], vel[s], acc[s], phase[s],
                       cycle[s])
        first = last
    for k in range(n):
        r = reference_at(params, k * dt)
        got = (tuple(pos[k]), tuple(vel[k]), tuple(acc[k]), int(phase[k]), int(cycle[k]))
        want = (r.position, r.velocity, r.acceleration, r.phase, r.cycle)
        assert got == want, (k, got, want)
        assert [math.copysign(1.0, v) for v in (*pos[k], *vel[k], *acc[k])] == \
            [math.copysign(1.0, v) for v in (*r.position, *r.velocity, *r.acceleration)], k
