"""Reading xytable bags into numpy arrays (no ROS graph needed: the bag's own schemas are used).

``load_run(path)`` accepts a rosbag2 directory (metadata.yaml + .mcap) or a bare .mcap file and
returns a :class:`RunData`. Samples are de-duplicated by their sample index (the lockstep
handshake may repeat sample 0).
"""
from __future__ import annotations

from dataclasses import dataclass, field
import os
from pathlib import Path

import numpy as np
import yaml

STATE = '/controller/state'
TRUTH = '/table/truth'
ENCODER = '/table/encoder'
REFERENCE = '/trajectory/reference'
DIAGNOSTICS = '/diagnostics'
SETPOINT = '/table/setpoint'
RUN_INFO_FILE = 'xytable_run.yaml'
PHASE_PATH = 1


class BagError(Exception):
    """A bag is missing, unreadable or lacks what the analysis needs; the message says which."""


@dataclass
class RunData:
    """Arrays of one run, SI units, one row per sample (sorted by sample index)."""

    path: str
    info: dict = field(default_factory=dict)
    topics: dict = field(default_factory=dict)        # topic -> message count in the bag
    state_sample: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    state_time_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    phase: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    cycle: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    mode: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    status: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    tracking_error: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    position_desired: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    parameters: np.ndarray = field(default_factory=lambda: np.zeros((0, 18)))
    force: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    da_command: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    saturated: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=bool))
    truth_sample: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    truth_position: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    encoder_sample: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    encoder_counts: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    encoder_status: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    ref_sample: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    ref_position: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    ref_phase: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    ref_cycle: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    sample_period_s: float = 0.0
    diagnostics: dict = field(default_factory=dict)   # status name -> last key/values


def _bag_paths(path: str) -> tuple[Path, Path | None]:
    p = Path(path)
    if not p.exists():
        raise BagError(f'{path}: no such bag (give a bag directory or an .mcap file)')
    if p.is_dir():
        if not (p / 'metadata.yaml').exists():
            mcaps = sorted(p.glob('*.mcap'))
            hint = (f'; it holds {mcaps[0].name} without metadata.yaml: the recorder was killed. '
                    f'Run ./xytable repair {path}') if mcaps else ''
            raise BagError(f'{path}: not a rosbag2 directory (no metadata.yaml){hint}')
        return p, p
    if p.suffix != '.mcap':
        raise BagError(f'{path}: expected a bag directory or an .mcap file')
    return p, p.parent


def _dedup(sample: np.ndarray) -> np.ndarray:
    """Indices of the first occurrence of each sample, in ascending sample order."""
    _, first = np.unique(sample, return_index=True)
    return first


def load_run(path: str) -> RunData:
    """Read a bag into a RunData."""
    from rosbags.highlevel import AnyReader
    bag, folder = _bag_paths(path)
    run = RunData(path=str(path))
    info_path = folder / RUN_INFO_FILE if folder else None
    if info_path is not None and info_path.exists():
        with open(info_path, encoding='utf-8') as fh:
            run.info = yaml.safe_load(fh) or {}
    st: dict[str, list] = {k: [] for k in ('sample', 't', 'phase', 'cycle', 'mode', 'status', 'err',
                                          'des', 'par', 'force', 'da', 'sat')}
    tr_s, tr_p, en_s, en_c, en_st, rf_s, rf_p, rf_ph, rf_cy = ([] for _ in range(9))
    try:
        with AnyReader([bag]) as reader:
            run.topics = {c.topic: c.msgcount for c in reader.connections}
            wanted = [c for c in reader.connections
                      if c.topic in (STATE, TRUTH, ENCODER, REFERENCE, DIAGNOSTICS)]
            for conn, _t, raw in reader.messages(connections=wanted):
                msg = reader.deserialize(raw, conn.msgtype)
                topic = conn.topic
                if topic == STATE:
                    st['sample'].append(msg.sample)
                    st['t'].append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
                    st['phase'].append(msg.phase)
                    st['cycle'].append(msg.cycle)
                    st['mode'].append(msg.mode)
                    st['status'].append(msg.status)
                    st['err'].append(msg.tracking_error)
                    st['des'].append(msg.position_desired)
                    st['par'].append(msg.parameters)
                    st['force'].append(msg.force)
                    st['da'].append(msg.da_command)
                    st['sat'].append(msg.saturated)
                elif topic == TRUTH:
                    tr_s.append(msg.sample)
                    tr_p.append(msg.position)
                elif topic == ENCODER:
                    en_s.append(msg.sample)
                    en_c.append((msg.x_counts, msg.y_counts))
                    en_st.append(msg.status)
                    run.sample_period_s = msg.sample_period_ns * 1e-9
                elif topic == REFERENCE:
                    for s in msg.samples:
                        rf_s.append(s.sample)
                        rf_p.append(s.position)
                        rf_ph.append(s.phase)
                        rf_cy.append(s.cycle)
                elif topic == DIAGNOSTICS:
                    for status in msg.status:
                        run.diagnostics[status.name] = {kv.key: kv.value for kv in status.values}
                        run.diagnostics[status.name]['_message'] = status.message
    except BagError:
        raise
    except Exception as exc:  # noqa: BLE001 - rosbags raises many reader errors
        raise BagError(f'{path}: cannot be read ({type(exc).__name__}: {exc}). If the recorder '
                       f'was killed, run ./xytable repair {path}') from None
    if st['sample']:
        idx = _dedup(np.asarray(st['sample'], dtype=np.int64))
        run.state_sample = np.asarray(st['sample'], dtype=np.int64)[idx]
        run.state_time_s = np.asarray(st['t'])[idx]
        run.phase = np.asarray(st['phase'], dtype=np.int64)[idx]
        run.cycle = np.asarray(st['cycle'], dtype=np.int64)[idx]
        run.mode = np.asarray(st['mode'], dtype=np.int64)[idx]
        run.status = np.asarray(st['status'], dtype=np.int64)[idx]
        run.tracking_error = np.asarray(st['err'], dtype=float)[idx]
        run.position_desired = np.asarray(st['des'], dtype=float)[idx]
        run.parameters = np.asarray(st['par'], dtype=float)[idx]
        run.force = np.asarray(st['force'], dtype=float)[idx]
        run.da_command = np.asarray(st['da'], dtype=np.int64)[idx]
        run.saturated = np.asarray(st['sat'], dtype=bool)[idx]
    if tr_s:
        idx = _dedup(np.asarray(tr_s, dtype=np.int64))
        run.truth_sample = np.asarray(tr_s, dtype=np.int64)[idx]
        run.truth_position = np.asarray(tr_p, dtype=float)[idx]
    if en_s:
        idx = _dedup(np.asarray(en_s, dtype=np.int64))
        run.encoder_sample = np.asarray(en_s, dtype=np.int64)[idx]
        run.encoder_counts = np.asarray(en_c, dtype=np.int64)[idx]
        run.encoder_status = np.asarray(en_st, dtype=np.int64)[idx]
    if rf_s:
        idx = _dedup(np.asarray(rf_s, dtype=np.int64))
        run.ref_sample = np.asarray(rf_s, dtype=np.int64)[idx]
        run.ref_position = np.asarray(rf_p, dtype=float)[idx]
        run.ref_phase = np.asarray(rf_ph, dtype=np.int64)[idx]
        run.ref_cycle = np.asarray(rf_cy, dtype=np.int64)[idx]
    return run


def bag_files(path: str) -> list[str]:
    """The .mcap files of a bag directory (or the file itself)."""
    if os.path.isdir(path):
        return sorted(str(p) for p in Path(path).glob('*.mcap'))
    return [path]
