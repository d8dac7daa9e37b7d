"""The real rig's effects (rig_dynamics), each against a closed-form case: the free oscillation
of the two-mass transmission at its frequency and decay, the current loop's step response,
the backlash's dead band, the Stribeck breakaway force, the drift's bound, the transport
delay; and every effect off is the Appendix plant, bit for bit."""
import dataclasses
import math

import numpy as np
import pytest

from xytable_hw_sim.plant import XYTablePlant
from xytable_hw_sim.rig_params import RigParams
from xytable_hw_sim.rig_dynamics import EffectAxis
from xytable_hw_sim.rig_effects import AxisEffects
from xytable_hw_sim.table2 import table2_axes

X, Y = table2_axes()
FRICTIONLESS = dataclasses.replace(Y, coulomb_pos_n=0.0, coulomb_neg_n=0.0, viscous_pos_nspm=0.0,
                                   viscous_neg_nspm=0.0, periodic_pos_n=0.0, periodic_neg_n=0.0)


def test_every_effect_off_is_the_appendix_plant_bit_for_bit():
    a = XYTablePlant(RigParams(X, Y), 3, (0.8, 0.8))
    b = XYTablePlant(RigParams(X, Y, effects=(AxisEffects(), AxisEffects()), delay_samples=0),
                     3, (0.8, 0.8))
    assert b.params.appendix
    for k in range(300):
        u = (int(900 * math.sin(0.05 * k)), int(700 * math.cos(0.07 * k)))
        ra, rb = a.step(*u), b.step(*u)
        assert a.encoder_counts() == b.encoder_counts() and ra == rb


def test_the_transmission_oscillates_at_its_resonance_with_its_damping():
    """Frictionless pair, released with the motor side 1 mm ahead: the relative motion is
    delta(t) = d0 exp(-zeta w t) (cos wd t + ...), wd = w sqrt(1 - zeta^2)."""
    f_r, zeta = 14.0, 0.08
    e = AxisEffects(resonance_hz=f_r, resonance_damping=zeta, motor_mass_fraction=0.3)
    ax = EffectAxis(FRICTIONLESS, e, 0.8, 0.005, 1, 'y')
    ax.zm += 0.001
    delta = []
    for _ in range(400):                      # 2 s
        ax.step(0.0, 0.0)
        delta.append(ax.zm - ax.zc)
    d = np.array(delta)
    t = 0.005 * np.arange(1, len(d) + 1)
    up = np.nonzero((d[:-1] < 0) & (d[1:] >= 0))[0]      # upward zero crossings
    t_up = t[up] - d[up] / (d[up + 1] - d[up]) * 0.005
    w = 2 * math.pi * f_r
    wd = w * math.sqrt(1 - zeta * zeta)
    assert 2 * math.pi / np.mean(np.diff(t_up)) == pytest.approx(wd, rel=0.005)
    peaks = [i for i in range(1, len(d) - 1) if d[i] > d[i - 1] and d[i] >= d[i + 1]]
    ratio = d[peaks[5]] / d[peaks[0]]
    expected = math.exp(-zeta * w * (t[peaks[5]] - t[peaks[0]]))
    assert ratio == pytest.approx(expected, rel=0.03)
    # momentum is conserved: the centre of mass does not move
    assert (0.3 * ax.zm + 0.7 * ax.zc) == pytest.approx(0.8 + 0.3 * 0.001, abs=1e-9)


@pytest.mark.parametrize('order,zeta', [(1, 0.7), (2, 0.5)])
def test_the_current_loop_step_response(order, zeta):
    f_c = 150.0
    e = AxisEffects(current_loop_hz=f_c, current_loop_order=order, current_loop_damping=zeta)
    ax = EffectAxis(FRICTIONLESS, e, 0.8, 0.005, 1, 'y')
    w = 2 * math.pi * f_c
    got = []
    for _ in range(4):
        for _ in range(ax.n_sub):
            got.append(ax.loop.step(1.0))
    t = ax.h * np.arange(1, len(got) + 1)
    if order == 1:
        want = 1 - np.exp(-w * t)
    else:
        wd = w * math.sqrt(1 - zeta * zeta)
        want = 1 - np.exp(-zeta * w * t) * (np.cos(wd * t) + zeta * w / wd * np.sin(wd * t))
    np.testing.assert_allclose(got, want, atol=1e-12)


def test_backlash_is_a_dead_band_of_the_transmission():
    band = 0.0004
    e = AxisEffects(resonance_hz=20.0, backlash_m=band, carriage_friction_share=0.5)
    ax = EffectAxis(Y, e, 0.8, 0.005, 1, 'y')
    for delta in (0.0, 0.5 * band - 1e-9, -0.5 * band + 1e-9):
        ax.zm = ax.zc + delta
        assert ax.spring_force() == 0.0
    ax.zm = ax.zc + 0.5 * band + 1e-4
    assert ax.spring_force() == pytest.approx(ax.k * 1e-4)
    # a small force on the motor side moves it across the band, then the spring takes it up
    # against the carriage's static friction (6.25 N): the carriage does not move
    ax = EffectAxis(Y, e, 0.8, 0.005, 1, 'y')
    force = 0.5 * Y.coulomb_pos_n + Y.periodic_pos_n + 1.0    # breaks the motor side away
    for _ in range(200):
        ax.step(force, 0.0)
    assert ax.zc == 0.8 and ax.vc == 0.0
    # at rest against the spring: delta = band / 2 + (F - motor friction) / k, within the
    # motor side's own static band
    assert 0.5 * band < ax.zm - ax.zc < 0.5 * band + force / ax.k


def test_stribeck_breakaway_force():
    rho = 1.4
    e = AxisEffects(stribeck_ratio=rho, stribeck_velocity_mps=0.002)
    p = dataclasses.replace(Y, periodic_pos_n=0.0, periodic_neg_n=0.0)
    breakaway = rho * p.coulomb_pos_n
    for force, moves in ((0.999 * breakaway, False), (1.001 * breakaway, True),
                         (1.1 * p.coulomb_pos_n, False)):        # above Coulomb, below breakaway
        ax = EffectAxis(p, e, 0.8, 0.005, 1, 'y')
        ax.step(force, 0.0)
        assert (ax.zm != 0.8) == moves, force
    # once moving fast the level is the Coulomb force: a force just above it keeps it moving
    ax = EffectAxis(p, e, 0.8, 0.005, 1, 'y')
    ax.vm = ax.vc = 0.2
    for _ in range(20):
        ax.step(1.05 * p.coulomb_pos_n + p.viscous_pos_nspm * 0.2, 0.0)
    assert ax.vm > 0.19


def test_coulomb_drift_stays_within_its_bound_and_moves():
    e = AxisEffects(coulomb_drift=0.15, coulomb_drift_rate_per_s=0.5)
    ax = EffectAxis(Y, e, 0.8, 0.005, 7, 'y')
    seen = []
    for _ in range(20000):
        ax.drift_step()
        seen.append(ax.drift)
    assert max(abs(v) for v in seen) <= 0.15 and np.std(seen) > 0.03
    again = EffectAxis(Y, e, 0.8, 0.005, 7, 'y')
    again.drift_step()
    assert again.drift == seen[0]                     # seeded, deterministic


def test_the_transport_delay_applies_each_code_that_many_samples_late():
    plant = XYTablePlant(RigParams(X, Y, ripple_enabled=False, delay_samples=2), 0, (0.8, 0.8))
    applied = [plant.step(k * 10, -k * 10).da_applied for k in range(1, 6)]
    assert applied == [(0, 0), (0, 0), (10, -10), (20, -20), (30, -30)]


def test_out_of_range_effects_are_refused_by_name():
    for bad, word in ((AxisEffects(backlash_m=0.001), 'need a flexible transmission'),
                      (AxisEffects(resonance_hz=-1.0), 'rig.y.resonance_hz'),
                      (AxisEffects(resonance_hz=10.0, carriage_friction_share=0.9),
                       'lower the share')):
        with pytest.raises(ValueError, match=word):
            XYTablePlant(RigParams(X, Y, effects=(AxisEffects(), bad)), 0)
