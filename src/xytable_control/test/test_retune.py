"""Tunable controller parameters (settings.retuned, XYTableController.retune): what is
tunable, how a change is checked, and that a retune between two samples is the controller
built with the new values from that sample on, with its state kept."""
import dataclasses

import pytest

from xytable_control.controller import XYTableController
from xytable_control.settings import (CONTROLLER_CORE_PARAMS, controller_config_from_params,
                                      default_controller_params, retuned, SAFETY_PREFIX,
                                      safety_from_params, TUNABLE_CONFIG_FIELDS)


def _cfg(**over):
    p = default_controller_params()
    p.update(over)
    return controller_config_from_params(p), safety_from_params(p)


def test_every_tunable_spec_maps_to_a_config_field_or_a_safety_limit():
    tunable = {s.name for s in CONTROLLER_CORE_PARAMS if s.tunable}
    assert tunable == set(TUNABLE_CONFIG_FIELDS) | {
        n for n in tunable if n.startswith(SAFETY_PREFIX)}
    fields = {f.name for f in dataclasses.fields(_cfg()[0])}
    assert set(TUNABLE_CONFIG_FIELDS.values()) <= fields
    assert {'sample_rate_hz', 'mode', 'friction_model'}.isdisjoint(tunable)   # fixed


def test_a_change_is_checked_as_at_start_up_and_leaves_the_arguments_alone():
    cfg, safety = _cfg()
    with pytest.raises(ValueError, match='fixed for a run'):
        retuned(cfg, safety, {'mode': 'pd'})
    with pytest.raises(ValueError, match='omega_c'):
        retuned(cfg, safety, {'omega_c_rad_s': -1.0})
    with pytest.raises(ValueError, match='travel limits'):
        retuned(cfg, safety, {'safety.travel_min_m': [1.5, 0.0]})
    new_cfg, new_safety = retuned(cfg, safety, {'omega_c_rad_s': 2 * cfg.omega_c_rad_s,
                                                'safety.following_error_m': [0.01, 0.02]})
    assert new_cfg.omega_c_rad_s == 2 * cfg.omega_c_rad_s and new_cfg is not cfg
    assert new_safety.following_error_m == (0.01, 0.02) and safety.following_error_m != (0.01, 0.02)


def test_a_latched_trip_stays_latched_through_new_limits():
    _cfg0, safety = _cfg()
    assert safety.check(7, (5.0, 0.8))                 # outside the travel limits
    again = safety.retuned(travel_max_m=(2.5, 2.5))
    assert again.trip == safety.trip and again.tripped_at == 7


def _drive(ctl, samples, start=0, retune_at=None, new_cfg=None):
    """Feed a slow ramp; return the DA commands."""
    out = []
    for k in range(start, start + samples):
        if k == retune_at:
            ctl.retune(new_cfg)
        cal = ctl.cfg.calibration
        # the table a little behind a slow ramp of the reference
        q = (0.80 + 2e-5 * k - 1e-4, 0.60 + 1e-5 * k - 1e-4)
        counts = tuple(round((q[a] - cal[a].encoder_offset_m) / cal[a].encoder_scale_m_per_count)
                       for a in (0, 1))
        ref = ((0.80 + 2e-5 * (k + 1), 0.60 + 1e-5 * (k + 1)), (0.004, 0.002), (0.0, 0.0))
        out.append(ctl.update(counts, *ref).da)
    return out


@pytest.mark.parametrize('gain', ['diagonal', 'covariance'])
def test_a_retune_changes_the_output_from_its_sample_on_and_keeps_the_state(gain):
    cfg, _ = _cfg(**{'adaptation.gain': gain})
    new_cfg = dataclasses.replace(cfg, omega_c_rad_s=2 * cfg.omega_c_rad_s,
                                  convergence_time_s=0.5 * cfg.convergence_time_s)
    plain, tuned = XYTableController(cfg), XYTableController(cfg)
    a = _drive(plain, 200)
    b = _drive(tuned, 200, retune_at=120, new_cfg=new_cfg)
    assert a[:120] == b[:120]                          # nothing before its sample
    assert a[120] != b[120]                            # the new gain from that sample on
    fresh = XYTableController(new_cfg)                 # what derives from the gains follows
    assert tuned.gains == fresh.gains and tuned.cfg is new_cfg
    assert tuned.bounds == fresh.bounds
    # the estimates and filters went on: not the controller restarted with the new values
    assert tuned.theta != fresh.theta
