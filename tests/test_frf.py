"""./xytable frf through the graph (lockstep): on the rig plant the fitted resonance and its
damping are the configured ones (3 %, 25 %); on the Appendix plant, through the driver and
the emulated board, the measurement is the sampled rigid axis of Table 2 (1 dB, 5 degrees
wherever the coherence is above 0.9, every line of 2-40 Hz)."""
import os

import pytest
import yaml
from helpers.cli import xytable


@pytest.mark.parametrize('plant,hardware', [('rig', 'emulator'), ('appendix', 'driver')])
def test_frf_through_the_graph(ros_env, tmp_path, plant, hardware):
    out = tmp_path / 'report'
    proc = xytable(['frf', '--plant', plant, '--hardware', hardware, '--bag',
                    str(tmp_path / 'bag'), '--out', str(out)], ros_env, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    doc = yaml.safe_load((out / 'frf.yaml').read_text())
    axis = doc['axes'][0]
    assert axis['axis'] == 'y' and axis['check']['verdict'] == 'met', axis['check']
    if plant == 'rig':
        fit, conf = axis['two_mass_fit'], axis['configured']
        assert abs(fit['resonance_hz'] / conf['resonance_hz'] - 1) <= 0.03, fit
        assert abs(fit['damping_ratio'] / conf['damping_ratio'] - 1) <= 0.25, fit
    else:
        check = axis['check']
        assert check['lines'] == check['lines_in_band'] >= 38
        assert check['max_db'] <= 1.0 and check['max_deg'] <= 5.0, check
    m = axis['margins']['as configured']
    assert m['crossover_hz'] > 0 and m['phase_margin_deg'] is not None
    assert (out / 'bode_y.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert 'Frequency response' in (out / 'frf.md').read_text()
