"""Consistency between the separately kept files: the controller's nominal model is the
paper's design model (Table 2), and the emulator starts where the trajectory starts."""
import pytest
from xytable_control.friction_model import friction_force, nominal_vector
from xytable_control.settings import (controller_config_from_params, default_controller_params,
                                      default_trajectory_params, trajectory_params_from_params)
from xytable_control.trajectory import start_position
from xytable_hw_sim.appendix_axis import AxisState, step_axis
from xytable_hw_sim.table2 import table2_axes


def test_controller_nominal_model_equals_table2():
    cfg = controller_config_from_params(default_controller_params())
    for nom, cal, true in zip(cfg.nominal, cfg.calibration, table2_axes()):
        assert nom.mass_kg == pytest.approx(true.mass_kg)
        assert nom.coulomb_pos_n == pytest.approx(true.coulomb_pos_n)
        assert nom.viscous_neg_nspm == pytest.approx(true.viscous_neg_nspm)
        assert nom.periodic_pos_n == pytest.approx(true.periodic_pos_n)
        assert nom.periodic_phase_pos_rad == pytest.approx(true.periodic_phase_pos_rad)
        assert nom.periodic_phase_neg_rad == pytest.approx(true.periodic_phase_neg_rad)
        assert nom.periodic_freq_radpm == pytest.approx(true.periodic_freq_radpm)
        assert cal.encoder_offset_m == pytest.approx(true.encoder_offset_m)
        assert cal.encoder_scale_m_per_count == pytest.approx(true.encoder_scale_m_per_count)
        assert cal.da_gain_counts_per_n == pytest.approx(true.da_gain_counts_per_n)


def test_g_hat_with_nominal_parameters_is_the_plants_friction_law():
    """ĝ(q, dq) of eq. (4) with nominal parameters equals the friction the plant applies."""
    cfg = controller_config_from_params(default_controller_params())
    theta = nominal_vector(*cfg.nominal)
    for axis, plant in enumerate(table2_axes()):
        for q in (0.55, 0.7, 0.8, 0.93):
            for v in (0.4, -0.4, 0.05, -0.05):
                s = AxisState(q, v)
                rec = step_axis(plant, s, 0.0, 1e-12)   # friction at (q, v) after no time
                g_hat = friction_force(theta, axis, q, v, cfg.nominal[axis].periodic_freq_radpm)
                assert g_hat == pytest.approx(rec.friction_n, rel=1e-6, abs=1e-6)


def test_emulator_default_start_is_the_trajectory_start():
    from xytable_hw_sim.params import packaged_defaults, REST_POSITION_M
    traj = trajectory_params_from_params(default_trajectory_params())
    assert list(REST_POSITION_M) == pytest.approx(list(start_position(traj)), abs=1e-12)
    assert packaged_defaults()['initial_position_m'] == list(REST_POSITION_M)
