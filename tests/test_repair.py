"""./xytable repair on damaged copies of the committed reference bag (no ROS graph): what it
recovered, against what the bag's metadata says was written."""
import os
import re
import shutil

import pytest
import yaml
from helpers.cli import ROOT

REF = os.path.join(ROOT, 'bags', 'reference_full_unknown_adaptive_100hz')


def _cut_copy(tmp_path, keep: float):
    bag = tmp_path / 'cut'
    shutil.copytree(REF, bag)
    mcap = next(bag.glob('*.mcap'))
    data = mcap.read_bytes()
    mcap.write_bytes(data[:int(len(data) * keep)])
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in meta['topics_with_message_count']}
    return bag, counts


def test_repair_of_a_bag_cut_in_half_reports_the_loss_per_topic(tmp_path):
    from xytable_analysis.bag_io import load_run
    from xytable_bag.repair import repair
    bag, counts = _cut_copy(tmp_path, 0.5)
    report = repair(str(bag))
    assert 'written according to metadata.yaml (exact)' in report, report
    row = re.search(r'/table/encoder\s+(\d+)\s+(\d+)\s+(\d+)', report)
    recovered, written, lost = (int(v) for v in row.groups())
    run = load_run(str(bag))
    assert recovered == len(run.encoder_sample) > 0 and written == counts['/table/encoder']
    assert lost == written - recovered > 0
    total_lost = sum(counts.values()) - sum(run.topics.values())
    assert f'loss: {total_lost} messages' in report, report


def test_repair_of_a_bag_with_no_message_left_says_so_and_changes_nothing(tmp_path):
    from xytable_bag.repair import repair, RepairError
    bag, counts = _cut_copy(tmp_path, 0.002)     # the file's first few hundred bytes
    before = sorted(os.listdir(bag))
    with pytest.raises(RepairError, match=rf'{sum(counts.values())} messages were written according to '
                                          r'metadata.yaml'):
        repair(str(bag))
    assert sorted(os.listdir(bag)) == before


def test_analyze_refuses_a_bag_without_encoder_samples(tmp_path):
    from xytable_analysis.bag_io import BagError
    from xytable_analysis.report import analyze
    from rosbags.rosbag2 import StoragePlugin, Writer
    from xytable_bag.typestore import rig_typestore
    bag = tmp_path / 'empty'
    w = Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP)
    w.open()
    w.add_connection('/table/encoder', 'xytable_msgs/msg/EncoderSample', typestore=rig_typestore())
    w.close()
    with pytest.raises(BagError, match='no encoder samples'):
        analyze([str(bag)])
