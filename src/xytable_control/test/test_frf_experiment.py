"""The FRF experiment's plan: the multisine's lines, RMS and period; the strokes' cruises hold
the excitation; the core commands PD + excitation and ends where the plan says."""
import numpy as np
import pytest

from xytable_control.frf_experiment import excitation, FrfCore, multisine, plan, total_samples
from xytable_control.identify_settings import default_frf_params, frf_from_params


def _cfg(**over):
    p = default_frf_params()
    p.update(over)
    return frf_from_params(p)


def test_the_multisine_has_its_lines_its_rms_and_nothing_between():
    cfg = _cfg()
    period = np.array(multisine(cfg, 1))
    assert len(period) == cfg.period_samples == 800
    assert np.sqrt(np.mean(period ** 2)) == pytest.approx(cfg.axes[1].excitation_rms_n)
    spec = np.abs(np.fft.rfft(period))
    lines = cfg.lines()
    assert lines[0] == 5 and all(l % 4 == 1 for l in lines)       # 1.25, 2.25, ... Hz
    others = np.delete(spec, lines)
    assert others.max() < 1e-9 * spec[lines].min()


def test_every_cruise_carries_the_excitation_and_only_the_cruises_do():
    cfg = _cfg()
    forces, cruises = excitation(cfg)
    assert len(forces) == total_samples(cfg)
    assert len(cruises) == cfg.axes[1].strokes
    carried = np.zeros(len(forces), dtype=bool)
    for axis, first, length, _seg in cruises:
        assert axis == 1 and length * cfg.sample_period_s > cfg.settle_s + cfg.period_s
        carried[first:first + length] = True
    y = np.array([f[1] for f in forces])
    assert np.all(y[~carried] == 0.0) and np.count_nonzero(y[carried]) > 0.99 * carried.sum()


def test_the_core_is_the_pd_plus_the_excitation_and_holds_at_the_end():
    cfg = _cfg()
    core = FrfCore(cfg)
    forces, cruises = excitation(cfg)
    _axis, first, _length, seg = cruises[0]
    cal = cfg.calibration[1]
    lo = cfg.axes[1].window_m[0]
    counts = int(round((lo - cal.encoder_offset_m) / cal.encoder_scale_m_per_count))
    out = None
    for k in range(first + 10):
        out = core.update(k, (0, counts))
    assert out.segment == seg and out.phase == 2           # cruising
    pd = cfg.axes[1].kp_npm * (out.reference_m[1] - out.position_m[1]) + \
        cfg.axes[1].kd_nspm * (0.0 - out.velocity_mps[1]) + \
        cfg.axes[1].kd_nspm * cfg.axes[1].velocity_mps * (1 if plan(cfg)[seg].target_m > lo else -1)
    assert out.force_n[1] == pytest.approx(pd + forces[first + 10][1], rel=1e-9)
    last = core.update(core.total - 1, (0, counts))
    assert last.done and last.da == (0, 0)


def test_a_cruise_too_short_for_a_period_is_refused():
    with pytest.raises(ValueError, match='shorter than settle_s'):
        _cfg(**{'experiment.y.velocity_mps': 1.0})
