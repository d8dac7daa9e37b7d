"""The recorder's per-message write into its rosbags MCAP bag, without rosbags' per-message
Python: :meth:`McapFastWrite.write` does what ``rosbags.rosbag2.Writer.write`` and its
``McapWriter.write`` (rosbags 0.11.9, pinned in requirements-lock.txt) do for one message, with
one ``struct`` pack instead of a record built in a BytesIO from five writes, and a set lookup
instead of a connection's search of a list of dataclasses (compared field by field).

The bytes written are rosbags' own, byte for byte (``tests/test_bag_write.py`` writes the same
messages both ways and compares the files): an MCAP Message record (opcode 0x05, the record's
length, channel id, sequence 0, log time, publish time = log time, the serialised message) in
the writer's open chunk, which its own ``close_chunk`` closes at 1 MiB; the chunk's message
index, the time range and the per-connection counts are kept as rosbags keeps them, so its
``close`` writes the same summary and metadata.yaml.

A writer this does not mirror (another storage plugin, per-message compression) is written
through rosbags' own ``write``.
"""
from __future__ import annotations

import struct

from rosbags.rosbag2 import Writer, WriterError
from rosbags.rosbag2.enums import CompressionMode
from rosbags.rosbag2.storage_mcap import McapWriter

MESSAGE_OPCODE = 0x05
# opcode, record length; channel id, sequence, log time, publish time (then the data)
_MESSAGE_HEAD = struct.Struct('<BQHIQQ')
_MESSAGE_FIXED = 2 + 4 + 8 + 8            # the record's bytes before its data
CHUNK_BYTES = 2**20                        # McapWriter closes its chunk beyond this


class McapFastWrite:
    """``write(connection, timestamp_ns, data)`` for one open rosbags Writer."""

    def __init__(self, writer: Writer) -> None:
        self._writer = writer
        storage = writer.storage
        self._mirrored = (isinstance(storage, McapWriter)
                          and writer.compression_mode != CompressionMode.MESSAGE)
        if not self._mirrored:
            self.write = writer.write           # type: ignore[method-assign]
        self._storage = storage
        self._ids: set[int] = set()

    def write(self, connection, timestamp: int, data: bytes) -> None:
        """One message, as rosbags' Writer.write writes it."""
        cid = connection.id
        if cid not in self._ids:
            if connection not in self._writer.connections:
                raise WriterError(f'Tried to write to unknown connection {connection!r}.')
            self._ids.add(cid)
        storage, writer = self._storage, self._writer
        chunk = storage.chunk
        if timestamp < storage.message_start_time:
            storage.message_start_time = timestamp
        if timestamp > storage.message_end_time:
            storage.message_end_time = timestamp
        storage.channel_stats[cid] += 1
        if timestamp < chunk.message_start_time:
            chunk.message_start_time = timestamp
        if timestamp > chunk.message_end_time:
            chunk.message_end_time = timestamp
        bio = chunk.bio
        chunk.msgs[cid].append((timestamp, bio.tell()))
        bio.write(_MESSAGE_HEAD.pack(MESSAGE_OPCODE, _MESSAGE_FIXED + len(data), cid, 0,
                                     timestamp, timestamp))
        bio.write(data)
        if bio.tell() > CHUNK_BYTES:
            storage.close_chunk()
        writer.counts[cid] += 1
        if timestamp < writer.min_timestamp:
            writer.min_timestamp = timestamp
        if timestamp > writer.max_timestamp:
            writer.max_timestamp = timestamp
