"""Friction identification (Section 2.3): the experiment core, the analysis, and
``./xytable identify`` through the node graph on the emulator and on the driver path."""
import dataclasses
import math
import os

import numpy as np
import pytest
import yaml
from helpers.cli import xytable

from xytable_analysis.identify import fit_axis
from xytable_bringup.engine.headless import identify_headless
from xytable_hw_sim.table2 import table2_axes

# The bands of the issue: Coulomb and viscous 5 %, frequency 2 %, amplitude 15 %, inertia 10 %.
BANDS = {'coulomb_pos_n': 0.05, 'coulomb_neg_n': 0.05, 'viscous_pos_nspm': 0.05,
         'viscous_neg_nspm': 0.05, 'periodic_freq_radpm': 0.02, 'periodic_pos_n': 0.15,
         'periodic_neg_n': 0.15, 'mass_kg': 0.10}
WINDOW = (0.35, 1.25)          # identify.yaml's experiment window, both axes
END_STOPS = (0.3, 1.3)


def _truth(axis: str, plant_overrides: dict | None = None):
    ap = dict(zip('xy', table2_axes()))[axis]
    for key, value in (plant_overrides or {}).items():
        a, _, name = key.partition('.')
        if a == axis:
            ap = dataclasses.replace(ap, **{name: float(value)})
    return ap


def _check_bands(values: dict, truth) -> list[str]:
    bad = []
    for key, tol in BANDS.items():
        ref = getattr(truth, key)
        if abs(values[key] - ref) > tol * abs(ref):
            bad.append(f'{key}: {values[key]:.4f} vs {ref:.4f} (band {tol:.0%})')
    # the phase (mod 2 pi) too: within 0.1 rad at the middle of the window
    for key in ('periodic_phase_pos_rad', 'periodic_phase_neg_rad'):
        mid = 0.5 * sum(WINDOW)
        d = (values[key] + values['periodic_freq_radpm'] * mid) - \
            (getattr(truth, key) + truth.periodic_freq_radpm * mid)
        if abs(math.remainder(d, 2 * math.pi)) > 0.1:
            bad.append(f'{key}: {values[key]:.3f} vs {getattr(truth, key):.3f} (mod 2 pi)')
    return bad


@pytest.fixture(scope='module')
def headless_run():
    return identify_headless(seed=3)


def test_experiment_stays_inside_its_window(headless_run):
    r = headless_run
    for i in (0, 1):
        lo, hi = r.true_position_m[:, i].min(), r.true_position_m[:, i].max()
        assert WINDOW[0] - 0.02 < lo and hi < WINDOW[1] + 0.02, (i, lo, hi)
        assert END_STOPS[0] < lo and hi < END_STOPS[1]
        assert hi - lo > 0.85            # and uses it: strokes from end to end


@pytest.mark.parametrize('axis', ['x', 'y'])
def test_fit_recovers_table2_headless(headless_run, axis):
    r = headless_run
    i = 'xy'.index(axis)
    fit = fit_axis(r.position_m[:, i], r.force_n[:, i], r.sample_period_s, r.phase)
    assert not _check_bands(fit.values, _truth(axis)), _check_bands(fit.values, _truth(axis))
    # the intervals are honest: the truth is inside 3 half-widths (95 % -> ~6 sigma)
    for key in ('coulomb_pos_n', 'viscous_neg_nspm', 'periodic_freq_radpm'):
        assert abs(fit.values[key] - getattr(_truth(axis), key)) < 3 * fit.ci95[key], key
    # the steady-state pairs (the paper's figure): one per cruise, both directions
    assert len(fit.pairs[1.0]) >= 5 and len(fit.pairs[-1.0]) >= 5


def test_fit_follows_changed_friction_headless():
    change = {'y.coulomb_pos_n': 12.5 * 1.3, 'y.coulomb_neg_n': 12.5 * 1.3,
              'y.viscous_pos_nspm': 13.0, 'y.viscous_neg_nspm': 13.0}
    r = identify_headless({'axes': 'y'}, seed=2, plant_overrides=change)
    fit = fit_axis(r.position_m[:, 1], r.force_n[:, 1], r.sample_period_s, r.phase)
    assert not _check_bands(fit.values, _truth('y', change))


def test_fit_refuses_an_axis_that_did_not_move():
    r = identify_headless({'axes': 'y'}, seed=1)
    with pytest.raises(ValueError, match='hardly moved'):
        fit_axis(r.position_m[:, 0], r.force_n[:, 0], r.sample_period_s, r.phase)


def test_nominal_file_errors_name_the_file(tmp_path):
    from xytable_bringup.graph.run_params import nominal_overrides
    with pytest.raises(ValueError, match='does not exist; write one with ./xytable identify'):
        nominal_overrides(str(tmp_path / 'missing.yaml'))
    bad = tmp_path / 'bad.yaml'
    bad.write_text('nominal:\n  x: {mass_kg: 1.0}\n')
    with pytest.raises(ValueError, match='nominal.x needs exactly'):
        nominal_overrides(str(bad))


def _identify(args, env, tmp_path, name):
    out = tmp_path / f'{name}.yaml'
    bag = tmp_path / f'{name}_bag'
    proc = xytable(['identify', '--out', str(out), '--bag', str(bag), *args], env, check=True)
    return yaml.safe_load(out.read_text()), str(bag), out, proc.stdout


def _cycle2_y_max(stdout: str) -> float:
    lines = stdout.split('tracking error (encoder), per cycle:')[1].splitlines()
    row = next(line for line in lines if line.split() and line.split()[0] == '2')
    return float(row.split()[3])


def test_identify_through_the_graph_then_track_with_it(ros_env, tmp_path):
    data, bag, out, stdout = _identify([], ros_env, tmp_path, 'emulator')
    for axis in ('x', 'y'):
        assert not _check_bands(data['nominal'][axis], _truth(axis)), (axis, stdout)
        assert set(data['ci95'][axis]) == set(data['nominal'][axis])
    for suffix in ('.md', '_force_velocity.png', '_periodogram.png'):
        assert os.path.getsize(str(out)[:-5] + suffix) > 1000
    # inside the table's travel, by the emulator's truth in the bag
    from xytable_analysis.bag_io import load_run
    run = load_run(bag)
    assert len(run.truth_position) >= run.info['total_samples']
    assert np.all((run.truth_position > END_STOPS[0]) & (run.truth_position < END_STOPS[1]))
    # the identified model as the controller's nominal: tracks within 1.3x of the packaged one
    packaged = xytable(['run', '--scenario', 'full', '--cycles', '2', '--bag',
                        str(tmp_path / 'packaged')], ros_env, check=True).stdout
    identified = xytable(['run', '--scenario', 'full', '--cycles', '2', '--bag',
                          str(tmp_path / 'identified'), '--nominal', str(out)], ros_env,
                         check=True).stdout
    assert _cycle2_y_max(identified) <= 1.3 * _cycle2_y_max(packaged), (identified, packaged)


def test_identified_values_follow_a_changed_plant(ros_env, tmp_path):
    change = {'y.coulomb_pos_n': 16.25, 'y.coulomb_neg_n': 16.25, 'y.viscous_pos_nspm': 13.0,
              'y.viscous_neg_nspm': 13.0}
    sets = [a for k, v in change.items() for a in ('--set', f'hw_sim.plant.{k}={v}')]
    data, *_ = _identify(['--axis', 'y', *sets], ros_env, tmp_path, 'changed')
    assert set(data['nominal']) == {'y'}
    assert not _check_bands(data['nominal']['y'], _truth('y', change))


def test_identify_through_the_driver_and_board(ros_env, tmp_path):
    data, bag, _, stdout = _identify(['--hardware', 'driver'], ros_env, tmp_path, 'driver')
    for axis in ('x', 'y'):
        assert not _check_bands(data['nominal'][axis], _truth(axis)), (axis, stdout)
    from xytable_analysis.bag_io import load_run
    run = load_run(bag)                      # no truth on the driver path: the encoder
    for i, axis in enumerate('xy'):
        cal = data['identification']
        assert cal['hardware'] == 'driver'
        p = run.info['parameters']['xytable_identify']
        q = p[f'calibration.{axis}.encoder_offset_m'] + \
            p[f'calibration.{axis}.encoder_scale_m_per_count'] * run.encoder_counts[:, i]
        assert END_STOPS[0] < q.min() and q.max() < END_STOPS[1]
    assert not np.any(run.encoder_status == 1)          # no fault (no end stop was hit)


def test_identify_refuses_a_bad_setting(ros_env, tmp_path):
    proc = xytable(['identify', '--set', 'identify.experiment.y.velocity_levels_mps=[0.5, -1]',
                    '--bag', str(tmp_path / 'b')], ros_env)
    assert proc.returncode == 2
    assert 'velocity_levels_mps' in proc.stderr + proc.stdout
