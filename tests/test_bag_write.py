"""The recorder's fast MCAP write (xytable_bag.mcap_write) against rosbags' own Writer.write:
the same messages, written both ways, give the same bag files byte for byte (chunks rolled
over at 1 MiB, with and without zstd), and both read back with rosbags."""
from __future__ import annotations

import os

import numpy as np
import pytest
from rosbags.rosbag2 import CompressionFormat, CompressionMode, Reader, StoragePlugin, Writer
from rosbags.rosbag2 import WriterError
from rosbags.typesys import get_typestore, Stores

from xytable_bag.mcap_write import McapFastWrite

TOPICS = (('/table/encoder', 'std_msgs/msg/UInt64'), ('/table/setpoint', 'std_msgs/msg/String'),
          ('/clock', 'rosgraph_msgs/msg/Clock'))


def _messages(n: int) -> list:
    """(topic index, log time [ns], CDR data): sizes and times of a recorder's stream, some
    out of order (a batch is sorted by reception, log times are the sample clock's)."""
    rng = np.random.default_rng(5)
    out, t = [], 1_700_000_000_000_000_000
    for i in range(n):
        t += int(rng.integers(0, 2_000_000))
        size = int(rng.choice([12, 40, 300, 2000]))
        stamp = t - (int(rng.integers(0, 5_000_000)) if i % 17 == 0 else 0)
        out.append((i % len(TOPICS), stamp, bytes(rng.integers(0, 256, size, dtype=np.uint8))))
    return out


def _write(path: str, messages: list, fast: bool, zstd: bool) -> None:
    store = get_typestore(Stores.ROS2_JAZZY)
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    if zstd:
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    writer.open()
    conns = [writer.add_connection(topic, msgtype, typestore=store) for topic, msgtype in TOPICS]
    write = McapFastWrite(writer).write if fast else writer.write
    for index, stamp, data in messages:
        write(conns[index], stamp, data)
    writer.close()


def _files(path: str) -> dict:
    out = {}
    for name in sorted(os.listdir(path)):
        with open(os.path.join(path, name), 'rb') as fh:
            out[name] = fh.read()
    return out


@pytest.mark.parametrize('zstd', [False, True])
def test_fast_write_gives_rosbags_bytes(tmp_path, zstd):
    messages = _messages(3000)               # ~2.2 MB: the chunk rolls over twice
    # the same bag name in two directories: the name is in the file (its metadata record)
    for where, fast in (('rosbags', False), ('fast', True)):
        os.makedirs(tmp_path / where)
        _write(str(tmp_path / where / 'run'), messages, fast=fast, zstd=zstd)
    ours, theirs = _files(str(tmp_path / 'fast' / 'run')), _files(str(tmp_path / 'rosbags' / 'run'))
    assert sorted(ours) == ['metadata.yaml', 'run.mcap']
    assert ours == theirs
    with Reader(str(tmp_path / 'fast' / 'run')) as reader:
        got = [(c.topic, t, bytes(d)) for c, t, d in reader.messages()]
    assert sorted(got, key=lambda m: m[1]) == sorted(
        ((TOPICS[i][0], t, d) for i, t, d in messages), key=lambda m: m[1])


def test_unknown_connection_is_refused(tmp_path):
    store = get_typestore(Stores.ROS2_JAZZY)
    writer = Writer(str(tmp_path / 'a'), version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    other = Writer(str(tmp_path / 'b'), version=9, storage_plugin=StoragePlugin.MCAP)
    other.open()
    stranger = other.add_connection('/x', 'std_msgs/msg/UInt64', typestore=store)
    with pytest.raises(WriterError, match='unknown connection'):
        McapFastWrite(writer).write(stranger, 1, b'\x00\x01\x00\x00')
    writer.close()
    other.close()
