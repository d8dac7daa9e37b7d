"""Repair a bag whose recorder was killed: ``./xytable repair BAG``. Pure (no rclpy).

A killed MCAP writer leaves its file without summary, footer or end magic, and rosbags leaves
no metadata.yaml; seeking readers refuse such a file. The repair streams the file from the
start, keeps every record up to the first damaged byte (every chunk the recorder closed:
its chunks are closed every ``flush_period_s``), and writes a new, complete rosbag2 bag in its
place with the schemas, channels, QoS profiles and messages it found, the RIHS01 type hashes
recomputed from the stored schemas, and the run description from ``xytable_run.yaml``. The
damaged original is kept beside it as ``<name>.mcap.damaged``.
"""
from __future__ import annotations

import json
import os
from pathlib import Path
import shutil

from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import get_types_from_msg, get_typestore, Stores
import yaml
from xytable_contract.codes import RECORDER_PROGRESS_FILE, RUN_INFO_FILE


class RepairError(Exception):
    """The bag cannot be repaired; the message says why."""


def _locate(path: str) -> tuple[Path, Path]:
    p = Path(path)
    if p.is_dir():
        mcaps = sorted(p.glob('*.mcap'))
        if not mcaps:
            raise RepairError(f'{path}: no .mcap file in this directory')
        return p, mcaps[0]
    if p.is_file() and p.suffix == '.mcap':
        return p.parent, p
    raise RepairError(f'{path}: no such bag directory or .mcap file')


def _is_intact(folder: Path) -> bool:
    if not (folder / 'metadata.yaml').exists():
        return False
    try:
        from rosbags.highlevel import AnyReader
        with AnyReader([folder]) as reader:
            for _ in reader.messages():
                pass
        return True
    except Exception:  # noqa: BLE001 - any reader error means: not intact
        return False


def scan(mcap_path: Path) -> tuple[dict, dict, list, str]:
    """Stream-read an MCAP up to its first damaged record.

    Returns (schemas by id, channels by id, messages [(channel id, log time, data)], how the
    stream ended).
    """
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    messages: list[tuple[int, int, bytes]] = []
    end = 'complete'
    with open(mcap_path, 'rb') as fh:
        try:
            for rec in StreamReader(fh, skip_magic=False).records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Message):
                    messages.append((rec.channel_id, rec.log_time, bytes(rec.data)))
        except Exception as exc:  # noqa: BLE001 - the truncated tail ends the stream
            end = f'stream ends in a damaged record ({type(exc).__name__})'
    return schemas, channels, messages, end


def _rewrite(tmp, folder, schemas, channels, messages, store, mcap_path) -> dict:
    """A new bag in ``tmp`` with every channel and message that survived, the run's
    description from its xytable_run.yaml; {topic: [messages, first, last log time [ns]]}."""
    writer = Writer(tmp, version=9, storage_plugin=StoragePlugin.MCAP)
    info = {}
    info_path = folder / RUN_INFO_FILE
    if info_path.exists():
        with open(info_path, encoding='utf-8') as fh:
            info = yaml.safe_load(fh) or {}
    for key, value in info.items():
        writer.set_custom_data(str(key), value if isinstance(value, str) else json.dumps(value))
    writer.set_custom_data('repaired_from', mcap_path.name)
    writer.open()
    conns = {}
    for cid, ch in sorted(channels.items()):
        sch = schemas.get(ch.schema_id)
        if sch is None:
            continue
        qos_raw = ch.metadata.get('offered_qos_profiles', '')
        try:
            qos = parse_qos(qos_raw) if qos_raw else []
        except Exception:  # noqa: BLE001 - keep the channel without QoS profiles
            qos = []
        conns[cid] = writer.add_connection(ch.topic, sch.name, msgdef=sch.data.decode('utf-8'),
                                           rihs01=store.hash_rihs01(sch.name),
                                           offered_qos_profiles=qos)
    per_topic: dict = {conn.topic: [0, None, None] for conn in conns.values()}
    for cid, t, data in messages:
        conn = conns.get(cid)
        if conn is None:
            continue
        writer.write(conn, t, data)
        row = per_topic[conn.topic]
        row[0] += 1
        row[1] = t if row[1] is None else min(row[1], t)
        row[2] = t if row[2] is None else max(row[2], t)
    writer.close()
    return per_topic


def recorder_progress(folder) -> dict | None:
    """The recorder's progress file (RECORDER_PROGRESS_FILE: ``closed``, ``messages`` per
    topic, ``log_time_ns``) as a dict; None when it is missing or unreadable."""
    try:
        doc = yaml.safe_load((Path(folder) / RECORDER_PROGRESS_FILE).read_text(encoding='utf-8'))
    except (OSError, yaml.YAMLError):
        return None
    return doc if isinstance(doc, dict) else None


def written(folder: Path) -> tuple[dict, str]:
    """What the recorder wrote, by its own account: ({topic: messages}, where from). From the
    bag's metadata.yaml when the recorder closed it (exact), else from its progress file (what
    was on disk at its last flush: a lower bound); ({}, why not) when neither is there."""
    meta = folder / 'metadata.yaml'
    if meta.exists():
        try:
            info = yaml.safe_load(meta.read_text(encoding='utf-8'))['rosbag2_bagfile_information']
            return ({t['topic_metadata']['name']: int(t['message_count'])
                     for t in info['topics_with_message_count']}, 'metadata.yaml (exact)')
        except (KeyError, TypeError, ValueError, yaml.YAMLError):
            pass
    doc = recorder_progress(folder)
    if doc is not None:
        try:
            return ({str(k): int(v) for k, v in (doc.get('messages') or {}).items()},
                    f'{RECORDER_PROGRESS_FILE} (on disk at the recorder\'s last flush, '
                    f'{"at its close" if doc.get("closed") else "before it stopped"}: at least)')
        except (AttributeError, TypeError, ValueError):
            pass
    return {}, 'neither metadata.yaml nor the recorder\'s progress file: unknown'


def recovery_report(per_topic: dict, expected: dict, source: str) -> tuple[list[str], int]:
    """The per-topic lines (recovered, time span, written, lost) and the messages lost."""
    lines = [f'  {"topic":<24} {"recovered":>9} {"written":>8} {"lost":>6}  log time span [s]']
    lost_total = 0
    for topic in sorted(set(per_topic) | set(expected)):
        n, t0, t1 = per_topic.get(topic, [0, None, None])
        want = expected.get(topic)
        lost = max(0, want - n) if want is not None else None
        lost_total += lost or 0
        span = f'{t0 * 1e-9:.3f} .. {t1 * 1e-9:.3f}' if n else '-'
        lines.append(f'  {topic:<24} {n:>9} {"?" if want is None else want:>8} '
                     f'{"?" if lost is None else lost:>6}  {span}')
    lines.append(f'written according to {source}')
    return lines, lost_total


def repair(path: str) -> str:
    """Repair the bag at ``path`` in place; return a report of what was recovered."""
    folder, mcap_path = _locate(path)
    if _is_intact(folder):
        return f'{folder}: bag is intact (metadata.yaml present, every message readable); nothing to do'
    schemas, channels, messages, end = scan(mcap_path)
    if not channels or not messages:
        expected, source = written(folder)
        what = 'no channel' if not channels else 'no message'
        raise RepairError(f'{mcap_path}: {what} survived ({end}): the file ends before the '
                          f'recorder\'s first complete chunk; '
                          f'{sum(expected.values()) if expected else "an unknown number of"} '
                          f'messages were written according to {source}. Nothing was changed')
    store = get_typestore(Stores.ROS2_JAZZY)
    for sch in schemas.values():
        store.register(get_types_from_msg(sch.data.decode('utf-8'), sch.name))
    expected, source = written(folder)
    tmp = folder.parent / (folder.name + '.repairing')
    if tmp.exists():
        shutil.rmtree(tmp)
    per_topic = _rewrite(tmp, folder, schemas, channels, messages, store, mcap_path)
    damaged = folder / (mcap_path.name + '.damaged')
    os.replace(mcap_path, damaged)
    new_mcap = next(tmp.glob('*.mcap'))
    os.replace(new_mcap, folder / mcap_path.name)
    meta_text = (tmp / 'metadata.yaml').read_text(encoding='utf-8')
    (folder / 'metadata.yaml').write_text(
        meta_text.replace(new_mcap.name, mcap_path.name), encoding='utf-8')
    shutil.rmtree(tmp, ignore_errors=True)
    table, lost = recovery_report(per_topic, expected, source)
    total = sum(row[0] for row in per_topic.values())
    lines = [f'{folder}: repaired; {end}', f'recovered {total} messages:', *table]
    if not expected:
        lines.append('loss: unknown (nothing says what was written)')
    elif lost:
        lines.append(f'loss: {lost} messages{" at least" if "least" in source else ""} '
                     '(the tail after the last readable record)')
    else:
        lines.append('loss: none of what ' + source.split(' (')[0] + ' counts')
    lines.append(f'original kept as {damaged}')
    return '\n'.join(lines)
