"""Eq. (8) with the run-in: exact on the path, smooth, starting and ending at rest."""
import math

import numpy as np
import pytest
from xytable_control.trajectory import (reference_at, start_position, total_samples,
                                        TrajectoryParams)
from xytable_contract.codes import (REFERENCE_HOLD as PHASE_HOLD, REFERENCE_PATH as PHASE_PATH,
                                    REFERENCE_RUN_IN as PHASE_RUN_IN)

P = TrajectoryParams()


def test_path_is_eq8():
    for t_path in np.linspace(0.0, P.cycles * P.cycle_s - 1e-6, 57):
        r = reference_at(P, P.path_start_s + t_path)
        psi = P.omega_rad_s * t_path
        assert r.phase == PHASE_PATH
        assert r.position[0] == pytest.approx(0.8 - 0.2 * math.cos(psi), abs=1e-12)
        assert r.position[1] == pytest.approx(0.8 - 0.2 * math.cos(psi + math.pi / 2), abs=1e-12)
        assert r.velocity[0] == pytest.approx(0.2 * P.omega_rad_s * math.sin(psi), abs=1e-12)
        assert r.acceleration[1] == pytest.approx(
            0.2 * P.omega_rad_s ** 2 * math.cos(psi + math.pi / 2), abs=1e-12)
        assert r.cycle == int(t_path // P.cycle_s) + 1


def test_derivatives_are_consistent_and_continuous():
    ts = np.arange(0.0, P.duration_s, 1e-4)
    refs = [reference_at(P, t) for t in ts]
    pos = np.array([r.position for r in refs])
    vel = np.array([r.velocity for r in refs])
    acc = np.array([r.acceleration for r in refs])
    np.testing.assert_allclose(np.gradient(pos, ts, axis=0)[2:-2], vel[2:-2], atol=1e-6)
    np.testing.assert_allclose(np.gradient(vel, ts, axis=0)[2:-2], acc[2:-2], atol=1e-5)
    assert np.max(np.abs(np.diff(acc, axis=0))) < 5e-3      # no acceleration step anywhere


def test_starts_and_ends_at_rest():
    r0 = reference_at(P, 0.0)
    assert r0.velocity == (0.0, 0.0) and r0.acceleration == (0.0, 0.0)
    assert r0.phase == PHASE_RUN_IN and r0.cycle == 0
    assert start_position(P) == r0.position
    r_end = reference_at(P, P.duration_s)
    assert r_end.phase == PHASE_HOLD
    assert max(map(abs, r_end.velocity)) < 1e-12


@pytest.mark.parametrize('psi0', [math.pi / 2, math.pi / 4, 0.0])
def test_shapes(psi0):
    p = TrajectoryParams(psi0_rad=psi0)
    pts = np.array([reference_at(p, p.path_start_s + t).position for t in np.linspace(0, p.cycle_s, 200)])
    if psi0 == 0.0:   # straight diagonal line
        np.testing.assert_allclose(pts[:, 0] - 0.8, pts[:, 1] - 0.8, atol=1e-12)
    else:
        r = np.hypot(pts[:, 0] - 0.8, pts[:, 1] - 0.8)
        assert (np.ptp(r) < 1e-12) == (psi0 == math.pi / 2)


def test_total_samples_and_validation():
    assert total_samples(P, 0.005) == int(P.duration_s / 0.005) + 1
    with pytest.raises(ValueError, match='radius_m'):
        TrajectoryParams(radius_m=-1.0).validate()
