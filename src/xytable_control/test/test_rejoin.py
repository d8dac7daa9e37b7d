"""The bumpless re-entry (rejoin.py): the blended reference starts at the table's state, stays
between the table and the task's reference, and joins it smoothly; its velocity and
acceleration are its derivatives."""
import numpy as np
import pytest

from xytable_control.rejoin import Rejoin, S1, S2

DT = 0.005


def _ref(k):
    """A circle like the task's (0.24 m radius, 0.66 m/s): position, velocity, acceleration,
    phase, cycle."""
    t = k * DT
    r, w = 0.24, 0.66 / 0.24
    pos = [0.8 + r * np.cos(w * t), 0.6 + r * np.sin(w * t)]
    vel = [-r * w * np.sin(w * t), r * w * np.cos(w * t)]
    acc = [-r * w * w * np.cos(w * t), -r * w * w * np.sin(w * t)]
    return (pos, vel, acc, 0.0, 1)


def _blended(r, ks):
    out = [r.apply(k, _ref(k)) for k in ks]
    return (np.array([o[0] for o in out]), np.array([o[1] for o in out]),
            np.array([o[2] for o in out]))


def test_it_starts_at_the_table_and_ends_on_the_reference():
    r = Rejoin(1.0, 0.5, DT)
    k0 = 400
    table_q, table_v = (1.08, 0.9), (0.0, -0.01)
    r.start(k0, table_q, table_v, _ref(k0))
    p0 = r.apply(k0, _ref(k0))
    np.testing.assert_allclose(p0[0], table_q, atol=1e-12)
    np.testing.assert_allclose(p0[1], table_v, atol=1e-12)
    np.testing.assert_allclose(p0[2], (0.0, 0.0), atol=1e-12)     # no acceleration step
    assert p0[3:] == _ref(k0)[3:]
    n = r.samples
    assert r.active(k0 + n - 1) and not r.active(k0 + n)
    assert r.apply(k0 + n, _ref(k0 + n)) == _ref(k0 + n)           # joined: the reference
    last = r.apply(k0 + n - 1, _ref(k0 + n - 1))
    np.testing.assert_allclose(last[0], _ref(k0 + n - 1)[0], atol=1e-6)
    np.testing.assert_allclose(last[1], _ref(k0 + n - 1)[1], atol=1e-3)
    assert r.started == [k0]


def test_its_velocity_and_acceleration_are_the_derivatives_of_its_position():
    r = Rejoin(0.8, 0.5, DT)
    k0 = 100
    r.start(k0, (1.08, 0.5), (0.02, 0.0), _ref(k0))
    ks = range(k0, k0 + r.samples)
    pos, vel, acc = _blended(r, ks)
    np.testing.assert_allclose(np.gradient(pos, DT, axis=0)[2:-2], vel[2:-2], atol=5e-4)
    np.testing.assert_allclose(np.gradient(vel, DT, axis=0)[2:-2], acc[2:-2], atol=5e-3)


def test_from_rest_it_stays_between_the_table_and_the_reference():
    """The table coasted 0.44 m off the circle: the re-entry never leaves the region the
    table and the reference span (no overshoot past the soft limits)."""
    r = Rejoin(0.5, 0.5, DT)
    k0 = 640
    p0 = (1.0808, 0.9)
    r.start(k0, p0, (0.0, 0.0), _ref(k0))
    ks = range(k0, k0 + r.samples)
    pos, _vel, _acc = _blended(r, ks)
    refs = np.array([_ref(k)[0] for k in ks])
    lo, hi = np.minimum(refs, p0), np.maximum(refs, p0)
    assert np.all(pos >= lo - 1e-12) and np.all(pos <= hi + 1e-12)


def test_the_duration_keeps_the_blends_acceleration_within_the_limit():
    r = Rejoin(0.5, 0.5, DT)
    ref0 = _ref(640)
    r.start(640, (1.0808, 0.9), (0.0, 0.0), ref0)
    for e, v in zip(r.e0, ref0[1]):
        T = r.duration_s
        assert S2 * abs(e) / T ** 2 + 2 * S1 * abs(v) / T <= 0.5 + 1e-9
    r.start(0, (0.81, 0.6), (0.0, 0.0), ([0.8, 0.6], [0.0, 0.0], [0.0, 0.0]))
    assert r.duration_s == pytest.approx(0.5)        # a small offset: the minimum
    r.start(0, (1.25, 0.6), (0.0, 0.0), ([0.8, 0.6], [0.0, 0.0], [0.0, 0.0]))
    assert r.duration_s == pytest.approx(np.sqrt(S2 * 0.45 / 0.5), abs=DT)


def test_a_duration_or_acceleration_of_zero_is_refused():
    with pytest.raises(ValueError, match='rejoin_time_s'):
        Rejoin(0.0, 0.5, DT)
    with pytest.raises(ValueError, match='rejoin_acceleration_mps2'):
        Rejoin(0.5, 0.0, DT)
