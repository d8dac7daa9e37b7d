"""bag_io: the vectorised decoding equals rosbags' per-message decoding; bad bags are named."""
import os
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from xytable_analysis.bag_io import BagError, ENCODER, FIELDS, load_run, STATE, TRUTH
from xytable_analysis.fast_decode import decode_topic

ROOT = Path(__file__).resolve().parents[3]
REF = ROOT / 'bags' / 'reference_full_unknown_adaptive_100hz'


@pytest.mark.parametrize('topic', [STATE, TRUTH, ENCODER])
def test_fast_decode_equals_per_message_decode(topic):
    with AnyReader([REF]) as reader:
        conn = next(c for c in reader.connections if c.topic == topic)
        raws = [raw for _, _, raw in reader.messages(connections=[conn])]
        fast = decode_topic(reader.typestore, conn.msgtype, raws, FIELDS[topic])
        assert fast is not None, 'the fixed-layout path should apply to this topic'
        for i, raw in enumerate(raws):
            msg = reader.typestore.deserialize_cdr(raw, conn.msgtype)
            for name in FIELDS[topic]:
                want = np.asarray(getattr(msg, name))
                np.testing.assert_array_equal(np.asarray(fast[name][i]).reshape(want.shape), want)


def test_load_run_arrays():
    run = load_run(str(REF))
    n = len(run.state_sample)
    assert n > 900 and run.parameters.shape == (n, 18) and run.tracking_error.shape == (n, 2)
    np.testing.assert_array_equal(run.encoder_sample, np.arange(len(run.encoder_sample)))
    assert run.sample_period_s == pytest.approx(0.01)


def test_bad_paths_are_named(tmp_path):
    with pytest.raises(BagError, match='no such bag'):
        load_run(str(tmp_path / 'missing'))
    (tmp_path / 'half').mkdir()
    (tmp_path / 'half' / 'half.mcap').write_bytes(b'\x89MCAP0\r\n garbage')
    with pytest.raises(BagError, match='repair'):
        load_run(str(tmp_path / 'half'))
    junk = tmp_path / 'junk.mcap'
    junk.write_bytes(os.urandom(100))
    with pytest.raises(BagError, match='cannot be read'):
        load_run(str(junk))
