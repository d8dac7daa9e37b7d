"""The Appendix plant against independent references (fine-step integration, closed forms)."""
import math
import random

import pytest
from xytable_hw_sim.appendix_axis import AxisState, round_half_away, step_axis
from xytable_hw_sim.plant import XYTablePlant
from xytable_hw_sim.rig_params import AxisParams, RigParams
from xytable_hw_sim.table2 import table2_axes

X, Y = table2_axes()


def appendix_level(p: AxisParams, z, sgn):
    """W of the Appendix, written out here from its formula (not the code under test):
    a_c + b_p sin(w_p z + (phi+ + phi-)/2 + (phi+ - phi-)/2 sgn(dz)), with the + or - parameter
    set for a direction and their mean at rest (sgn 0)."""
    a_c = {1.0: p.coulomb_pos_n, -1.0: p.coulomb_neg_n}.get(sgn, 0.5 * (p.coulomb_pos_n + p.coulomb_neg_n))
    b_p = {1.0: p.periodic_pos_n, -1.0: p.periodic_neg_n}.get(sgn, 0.5 * (p.periodic_pos_n + p.periodic_neg_n))
    mean = 0.5 * (p.periodic_phase_pos_rad + p.periodic_phase_neg_rad)
    half = 0.5 * (p.periodic_phase_pos_rad - p.periodic_phase_neg_rad)
    return a_c + b_p * math.sin(p.periodic_freq_radpm * z + mean + half * sgn)


def fine_step_reference(p: AxisParams, z, v, force, dt, n_sub=4000):
    """Independent fine-step integration of the same model over one sample.

    Semi-analytic nowhere: explicit RK2 on m dv/dt = F - d W - a_v v with W held over the
    (sub)interval, a zero crossing of v located by linear interpolation inside a substep, and
    the stick/breakaway test redone at rest.
    """
    h = dt / n_sub
    t = 0.0
    w_held = None
    d = 0.0
    while t < dt - 1e-15:
        if v == 0.0:
            w_rest = appendix_level(p, z, 0.0)
            if abs(force) <= w_rest:
                return z, 0.0
            d = 1.0 if force > 0 else -1.0
            w_held = w_rest
        elif w_held is None:
            d = 1.0 if v > 0 else -1.0
            w_held = appendix_level(p, z, d)
        a_v = p.viscous_pos_nspm if d > 0 else p.viscous_neg_nspm
        def acc(vv):
            return (force - d * w_held - a_v * vv) / p.mass_kg
        step = min(h, dt - t)
        k1 = acc(v)
        v_mid = v + 0.5 * step * k1
        k2 = acc(v_mid)
        v_new = v + step * k2
        if v != 0.0 and v_new * v < 0.0:          # crossed zero inside this substep
            frac = v / (v - v_new)
            z += v * frac * step * 0.5
            t += frac * step
            v = 0.0
            w_held = None
            continue
        z += step * v_mid
        v = v_new
        t += step
    return z, v


@pytest.mark.parametrize('params', [X, Y], ids=['x', 'y'])
def test_agrees_with_fine_step_integration(params):
    rng = random.Random(7)
    dt = 0.005
    z_exact = AxisState(0.8, 0.0)
    z_ref, v_ref = 0.8, 0.0
    w = params.coulomb_pos_n
    worst = 0.0
    for k in range(120):
        # forces around the breakaway level: sticking, breaking away and reversing
        force = (1.6 * w) * math.sin(0.15 * k) + rng.uniform(-0.3, 0.3) * w
        step_axis(params, z_exact, force, dt)
        z_ref, v_ref = fine_step_reference(params, z_ref, v_ref, force, dt)
        worst = max(worst, abs(z_exact.position_m - z_ref))
        # keep both on the same branch after a stop: the reference's interpolation is approximate
        if (z_exact.velocity_mps == 0.0) != (v_ref == 0.0) and abs(v_ref) < 1e-6:
            v_ref = z_exact.velocity_mps
    assert worst < 0.01 * params.encoder_scale_m_per_count, worst


def test_sticks_when_force_below_breakaway():
    s = AxisState(0.8, 0.0)
    w_rest = appendix_level(Y, 0.8, 0.0)
    rec = step_axis(Y, s, 0.999 * w_rest, 0.005)
    assert s.position_m == 0.8 and s.velocity_mps == 0.0
    assert rec.stuck and rec.friction_n == pytest.approx(0.999 * w_rest)


def test_breakaway_closed_form():
    s = AxisState(0.8, 0.0)
    w_rest = appendix_level(Y, 0.8, 0.0)
    force = w_rest + 5.0
    dt = 0.005
    step_axis(Y, s, force, dt)
    tau = Y.mass_kg / Y.viscous_pos_nspm
    v_ss = 5.0 / Y.viscous_pos_nspm
    assert s.velocity_mps == pytest.approx(v_ss * (1 - math.exp(-dt / tau)), rel=1e-12)
    assert s.position_m - 0.8 == pytest.approx(v_ss * (dt - tau * (1 - math.exp(-dt / tau))), rel=1e-9)


def test_reversal_inside_a_sample_closed_form():
    z0, v0, dt = 0.8, 0.05, 0.005
    force = -60.0                                     # well beyond the breakaway level of y
    s = AxisState(z0, v0)
    rec = step_axis(Y, s, force, dt)
    assert rec.reversals == 1 and s.velocity_mps < 0.0
    # phase 1: moving +, W held at z0 with the + phase, until v = 0
    m, av = Y.mass_kg, Y.viscous_pos_nspm
    tau = m / av
    w1 = appendix_level(Y, z0, 1.0)
    vss1 = (force - w1) / av
    t1 = tau * math.log((v0 - vss1) / (-vss1))
    z1 = z0 + vss1 * t1 + (v0 - vss1) * tau * (1 - math.exp(-t1 / tau))
    # phase 2: from rest, breakaway level at z1 (mean phase), moving -
    w2 = appendix_level(Y, z1, 0.0)
    vss2 = (force + w2) / Y.viscous_neg_nspm
    t2 = dt - t1
    z2 = z1 + vss2 * t2 - vss2 * tau * (1 - math.exp(-t2 / tau))
    assert s.position_m == pytest.approx(z2, abs=1e-12)
    assert s.velocity_mps == pytest.approx(vss2 * (1 - math.exp(-t2 / tau)), rel=1e-9)


def test_stops_and_sticks_inside_a_sample():
    s = AxisState(0.8, 0.002)
    rec = step_axis(Y, s, 0.0, 0.005)    # coasting against friction: stops, F = 0 cannot break away
    assert rec.reversals == 1 and rec.stuck and s.velocity_mps == 0.0
    assert s.position_m > 0.8


def test_quantization_rounds_half_away_from_zero():
    assert round_half_away(2.5) == 3 and round_half_away(-2.5) == -3
    assert round_half_away(2.4999) == 2 and round_half_away(-0.5) == -1
    rig = RigParams(X, Y, ripple_enabled=False)
    fac = X.encoder_scale_m_per_count
    plant = XYTablePlant(rig, 0, (X.encoder_offset_m + 10.5 * fac, Y.encoder_offset_m))
    assert plant.encoder_counts() == (11, 0)
    plant = XYTablePlant(rig, 0, (X.encoder_offset_m + 10.49 * fac, Y.encoder_offset_m - 0.7 * Y.encoder_scale_m_per_count))
    assert plant.encoder_counts() == (10, -1)


def _run(seed, ripple=True, n=400):
    """Encoder counts and the ripple force per sample of a plant driven by a fixed input."""
    plant = XYTablePlant(RigParams(X, Y, ripple_enabled=ripple), seed, (0.8, 0.8))
    out, ripple_n = [], []
    for k in range(n):
        rec = plant.step(int(900 * math.sin(0.05 * k)), int(700 * math.cos(0.07 * k)))
        out.append(plant.encoder_counts())
        ripple_n.append((rec.axes[0].disturbance_n, rec.axes[1].disturbance_n))
    return out, ripple_n


def test_deterministic_bit_identical():
    a, _ = _run(3)
    b, _ = _run(3)
    c, _ = _run(4)
    assert a == b
    assert a != c


def test_ripple_switch_changes_only_the_ripple():
    """Ripple on: 2 a_n (rand - 0.5) per axis and sample from random.Random(seed), x first,
    as the Appendix draws it; off: no ripple force, and the seed no longer matters."""
    import random
    on, ripple_on = _run(3)
    off, ripple_off = _run(3, ripple=False)
    off_other, _ = _run(5, ripple=False)
    assert off == off_other and on != off
    assert all(r == (0.0, 0.0) for r in ripple_off)
    rng = random.Random(3)
    expected = [(2.0 * X.ripple_n * (rng.random() - 0.5), 2.0 * Y.ripple_n * (rng.random() - 0.5))
                for _ in ripple_on]
    assert ripple_on == expected


def test_saturation_is_clamped_and_counted():
    plant = XYTablePlant(RigParams(X, Y, ripple_enabled=False), 0, (0.8, 0.8))
    rec = plant.step(5000, -5000)
    assert rec.da_applied == (2047, -2048) and rec.saturated == (True, True)
    assert plant.saturation_count == 2


@pytest.mark.parametrize('field,value', [('mass_kg', -1.0), ('coulomb_pos_n', -2.0),
                                         ('encoder_scale_m_per_count', 0.0),
                                         ('mass_kg', float('nan'))])
def test_invalid_parameters_are_refused_by_name(field, value):
    bad = AxisParams(**{**X.__dict__, field: value})
    with pytest.raises(ValueError, match=field):
        XYTablePlant(RigParams(bad, Y), 0)


def test_sample_rate_range():
    with pytest.raises(ValueError, match='sample_rate_hz'):
        XYTablePlant(RigParams(X, Y, sample_period_s=1.0 / 50.0), 0)


def test_end_stops_stop_the_axis_on_the_stop_and_say_so():
    from xytable_hw_sim.plant import WORKING_AREA_M, XYTablePlant
    from xytable_hw_sim.rig_params import RigParams
    from xytable_hw_sim.table2 import table2_axes
    x, y = table2_axes()
    plant = XYTablePlant(RigParams(x, y, 0.005, ripple_enabled=False), 1, (1.29, 0.8))
    hits = []
    for _ in range(200):                       # full positive current on x: into the stop
        plant.step(2047, 0)
        hits = plant.hit_end_stops(WORKING_AREA_M)
        if hits:
            break
    assert hits and hits[0].startswith('x = 1.3') and 'end stop at 1.3 m' in hits[0]
    assert plant.position_m[0] == 1.3 and plant.velocity_mps[0] == 0.0
    assert plant.hit_end_stops(WORKING_AREA_M) == []     # on the stop, not beyond it
