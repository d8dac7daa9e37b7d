"""The emulator's compiled engine (fast_plant, emulator_kernels) against the Python plant and
packers: the same states, records, end stops and message bytes, sample for sample."""
import random
import struct

import pytest
from xytable_hw_sim import conversions
from xytable_hw_sim.fast_plant import CompiledPlant, EncoderCdr, TruthCdr
from xytable_hw_sim.plant import XYTablePlant
from xytable_hw_sim.rig_effects import AxisEffects
from xytable_hw_sim.rig_params import RigParams
from xytable_hw_sim.table2 import table2_axes

TRAVEL = (0.3, 1.3, 0.3, 1.3)


def _pair(seed: int, ripple: bool = True, dt: float = 0.001, start=(0.8, 0.8)):
    x, y = table2_axes()
    rig = RigParams(x, y, dt, ripple_enabled=ripple)
    return XYTablePlant(rig, seed, start), CompiledPlant(rig, seed, start)


@pytest.mark.parametrize('seed, ripple, dt', [(1, True, 0.001), (7, False, 0.001),
                                              (3, True, 0.005), (11, True, 0.0005)])
def test_compiled_plant_steps_as_the_python_plant(seed, ripple, dt):
    """Random DA codes beyond the converter's range (saturation), rests of zero current
    (sticking, breakaway, reversals) and runs into the end stops: every sample's state, record,
    end-stop verdict, encoder and truth CDR are the Python plant's, bit for bit."""
    py, c = _pair(seed, ripple, dt)
    enc_py, truth_py = conversions.packers(py, 'xytable')
    enc_c, truth_c = conversions.packers(c, 'xytable')
    assert isinstance(enc_c, EncoderCdr) and isinstance(truth_c, TruthCdr)
    assert not isinstance(enc_py, EncoderCdr)
    assert enc_c.pack(c, 0, 0, 10**6, 0) == enc_py.pack(py, 0, 0, 10**6, 0)
    assert truth_c.pack(c, None, 0, 0) == truth_py.pack(py, None, 0, 0)
    rng = random.Random(seed)
    hits = 0
    for k in range(1, 3000 + int(2.0 / dt)):
        da = (rng.randint(-2600, 2600), rng.randint(-2600, 2600)) if k % 400 > 80 else (0, 0)
        if 3000 <= k < 3000 + int(1.5 / dt):      # full current into the end stops for 1.5 s
            da = (2600, -2600)
        ra, rb = py.step(*da), c.step(*da)
        assert (ra.da_applied, ra.saturated) == (rb.da_applied, rb.saturated)
        for sa, sb in zip(ra.axes, rb.axes):
            assert (sa.friction_n, sa.motor_force_n, sa.disturbance_n, sa.stuck) == \
                (sb.friction_n, sb.motor_force_n, sb.disturbance_n, sb.stuck)
        ha, hb = py.hit_end_stops(TRAVEL), c.hit_end_stops(TRAVEL)
        assert ha == hb
        hits += bool(ha)
        assert (py.position_m, py.velocity_mps) == (c.position_m, c.velocity_mps)
        t_ns = k * 1_000_000 + 1_700_000_000 * 10**9
        assert enc_c.pack(c, k, t_ns, 10**6, k % 3) == enc_py.pack(py, k, t_ns, 10**6, k % 3)
        assert truth_c.pack(c, rb, k, t_ns) == truth_py.pack(py, ra, k, t_ns)
    assert hits > 0 and py.saturation_count == c.saturation_count > 0
    assert py.encoder_counts() == c.encoder_counts()


def test_an_obstacle_stops_the_compiled_plant_as_the_python_plant():
    py, c = _pair(2)
    for _ in range(300):
        py.step(900, 0)
        c.step(900, 0)
        assert py.block(0, 0.85, -1.0) == c.block(0, 0.85, -1.0)
        assert py.position_m == c.position_m and py.velocity_mps == c.velocity_mps
    assert c.position_m[0] == 0.85 and c.velocity_mps[0] == 0.0


def test_what_struct_refuses_is_left_to_the_python_packer():
    """A position beyond the encoder's int32 counts, or a second beyond int32: the kernel
    writes nothing and the Python packer's error is the one raised, as with engine python."""
    py, c = _pair(1)
    enc_c, truth_c = conversions.packers(c, 'xytable')
    c.state[0, 0] = 1.0e6                  # 1e6 m / 1e-5 m a count: beyond int32
    with pytest.raises(struct.error):
        enc_c.pack(c, 1, 0, 10**6, 0)
    c.state[0, 0] = 0.8
    with pytest.raises(struct.error):
        truth_c.pack(c, None, 1, 2**31 * 10**9)
    assert enc_c.pack(c, 1, 0, 10**6, 0) == conversions.packers(py, 'xytable')[0].pack(
        py, 1, 0, 10**6, 0)


def test_a_plant_with_rig_effects_has_no_kernel():
    x, y = table2_axes()
    rig = RigParams(x, y, 0.001, effects=(AxisEffects(resonance_hz=30.0), AxisEffects()))
    with pytest.raises(ValueError, match='Appendix plant'):
        CompiledPlant(rig, 1, (0.8, 0.8))
    plant = XYTablePlant(rig, 1, (0.8, 0.8))
    assert conversions.engine_of(plant) == 'python'
    assert not isinstance(conversions.packers(plant, 'xytable')[0], EncoderCdr)
