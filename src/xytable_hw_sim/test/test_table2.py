"""The one Table 2 -> SI conversion."""
import math

import pytest
from xytable_hw_sim.table2 import axis_params_from_table2, load_table2


def test_table2_converted_to_si():
    t = load_table2()
    x = axis_params_from_table2(t['x'])
    y = axis_params_from_table2(t['y'])
    assert x.mass_kg == 46.5 and y.mass_kg == 4.3
    assert x.coulomb_pos_n == pytest.approx(45.0) and y.coulomb_neg_n == pytest.approx(12.5)
    assert x.viscous_pos_nspm == pytest.approx(6.0) and y.viscous_pos_nspm == pytest.approx(10.0)
    assert x.periodic_freq_radpm == pytest.approx(1000 / 9.7)
    assert x.periodic_phase_pos_rad == pytest.approx(-815 / 9.7)
    assert y.periodic_phase_neg_rad == pytest.approx(-820 / 10.5)
    assert x.ripple_n == pytest.approx(6.25) and y.ripple_n == pytest.approx(2.5)
    assert x.da_gain_counts_per_n == pytest.approx(8.0605)
    assert y.encoder_offset_m == pytest.approx(1.17)
    assert x.encoder_scale_m_per_count == pytest.approx(3.5316e-6)
    # the paper: a_n is about 4 % of the maximum motor force (2048 counts / K)
    assert 0.02 < x.ripple_n / (2048 / x.da_gain_counts_per_n) < 0.05
    assert math.isfinite(y.periodic_phase_pos_rad)


def test_missing_key_is_named(tmp_path):
    p = tmp_path / 't.yaml'
    p.write_text('x: {theta_kg: 1}\ny: {theta_kg: 1}\n')
    with pytest.raises(ValueError, match='a_c_pos_mN'):
        load_table2(str(p))
