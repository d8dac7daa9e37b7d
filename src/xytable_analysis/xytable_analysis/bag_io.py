"""Reading xytable bags into numpy arrays (no ROS graph needed: the bag's own schemas are used).

``load_run(path)`` accepts a rosbag2 directory (metadata.yaml + .mcap) or a bare .mcap file and
returns a :class:`RunData`. Samples are de-duplicated by their sample index (the lockstep
handshake may repeat sample 0).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from xytable_contract import topics as _t
from xytable_contract.codes import REFERENCE_PATH as PHASE_PATH, RUN_INFO_FILE

STATE = _t.absolute(_t.CONTROLLER_STATE_TOPIC)
TRUTH = _t.absolute(_t.TRUTH_TOPIC)
ENCODER = _t.absolute(_t.ENCODER_TOPIC)
REFERENCE = _t.absolute(_t.REFERENCE_TOPIC)
DIAGNOSTICS = _t.DIAGNOSTICS_TOPIC
SETPOINT = _t.absolute(_t.SETPOINT_TOPIC)
PARAMETER_CHANGES = _t.absolute(_t.PARAMETER_CHANGES_TOPIC)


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
    # tunable parameters set during the run: {sample, time_s, node, name, value, previous}
    parameter_changes: list = field(default_factory=list)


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


FIELDS = {
    STATE: {'sample': ('<u8', 1), 'phase': ('u1', 1), 'cycle': ('<u4', 1), 'mode': ('u1', 1),
            'status': ('u1', 1), 'tracking_error': ('<f8', 2), 'position_desired': ('<f8', 2),
            'parameters': ('<f8', 18), 'force': ('<f8', 2), 'da_command': ('<i4', 2),
            'saturated': ('u1', 2)},
    TRUTH: {'sample': ('<u8', 1), 'position': ('<f8', 2)},
    ENCODER: {'sample': ('<u8', 1), 'sample_period_ns': ('<u4', 1), 'x_counts': ('<i4', 1),
              'y_counts': ('<i4', 1), 'status': ('u1', 1)},
}


def _decode(reader, msgtype: str, raws: list, fields: dict) -> dict:
    """Decode the wanted fields of one topic: vectorised when the layout is fixed, else one
    message at a time with the bag's own schema."""
    from xytable_analysis.fast_decode import decode_topic
    store = reader.typestore
    out = decode_topic(store, msgtype, raws, fields)
    if out is not None:
        return out
    cols: dict[str, list] = {name: [] for name in fields}
    for raw in raws:
        msg = store.deserialize_cdr(raw, msgtype)
        for name in fields:
            cols[name].append(getattr(msg, name))
    return {name: np.asarray(v, dtype=fields[name][0]) for name, v in cols.items()}


def _dedup(sample: np.ndarray) -> np.ndarray:
    """Indices of the first occurrence of each sample, in ascending sample order."""
    _, first = np.unique(sample, return_index=True)
    return first


def load_run(path: str) -> RunData:
    """Read a bag into a RunData."""
    bag, folder = _bag_paths(path)
    run = RunData(path=str(path))
    info_path = folder / RUN_INFO_FILE if folder else None
    if info_path is not None and info_path.exists():
        with open(info_path, encoding='utf-8') as fh:
            run.info = yaml.safe_load(fh) or {}
    try:
        decoded, ref = _read(bag, run)
    except BagError:
        raise
    except Exception as exc:  # noqa: BLE001 - rosbags raises many reader errors
        raise BagError(f'{path}: cannot be read ({type(exc).__name__}: {exc}). If the recorder '
                       f'was killed, run ./xytable repair {path}') from None
    _fill(run, decoded, ref)
    return run


def _read(bag, run: RunData) -> tuple[dict, list]:
    """The fixed-layout topics decoded in bulk, the reference samples, and the diagnostics
    (into ``run``), from one pass over the bag."""
    from rosbags.highlevel import AnyReader
    raws: dict[str, list] = {STATE: [], TRUTH: [], ENCODER: []}
    ref: list[tuple] = []
    decoded: dict[str, dict] = {}
    with AnyReader([bag]) as reader:
        run.topics = {c.topic: c.msgcount for c in reader.connections}
        types = {c.topic: c.msgtype for c in reader.connections}
        wanted = [c for c in reader.connections
                  if c.topic in (STATE, TRUTH, ENCODER, REFERENCE, DIAGNOSTICS,
                                 PARAMETER_CHANGES)]
        for conn, _t, raw in reader.messages(connections=wanted):
            topic = conn.topic
            if topic in raws:
                raws[topic].append(raw)
                continue
            msg = reader.deserialize(raw, conn.msgtype)
            if topic == REFERENCE:
                ref += [(s.sample, s.position, s.phase, s.cycle) for s in msg.samples]
            elif topic == PARAMETER_CHANGES:
                run.parameter_changes.append({
                    'sample': int(msg.sample), 'node': msg.node, 'name': msg.name,
                    'value': msg.value, 'previous': msg.previous,
                    'time_s': msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec})
            else:
                for status in msg.status:
                    run.diagnostics[status.name] = {kv.key: kv.value for kv in status.values}
                    run.diagnostics[status.name]['_message'] = status.message
        for topic, fields in FIELDS.items():
            if raws[topic]:
                decoded[topic] = _decode(reader, types[topic], raws[topic], fields)
    return decoded, ref


def _fill(run: RunData, decoded: dict, ref: list) -> None:
    """The per-sample series of ``run`` (each deduplicated by sample index)."""
    enc = decoded.get(ENCODER)
    if enc:
        period = enc['sample_period_ns']
        run.sample_period_s = float(period[-1]) * 1e-9
        idx = _dedup(enc['sample'].astype(np.int64))
        run.encoder_sample = enc['sample'].astype(np.int64)[idx]
        run.encoder_counts = np.stack([enc['x_counts'], enc['y_counts']], axis=1).astype(np.int64)[idx]
        run.encoder_status = enc['status'].astype(np.int64)[idx]
    st = decoded.get(STATE)
    if st:
        idx = _dedup(st['sample'].astype(np.int64))
        run.state_sample = st['sample'].astype(np.int64)[idx]
        run.state_time_s = run.state_sample * run.sample_period_s
        for name in ('phase', 'cycle', 'mode', 'status', 'da_command'):
            setattr(run, name, st[name].astype(np.int64)[idx])
        for name in ('tracking_error', 'position_desired', 'parameters', 'force'):
            setattr(run, name, st[name][idx])
        run.saturated = st['saturated'].astype(bool)[idx]
    tr = decoded.get(TRUTH)
    if tr:
        idx = _dedup(tr['sample'].astype(np.int64))
        run.truth_sample = tr['sample'].astype(np.int64)[idx]
        run.truth_position = tr['position'][idx]
    if ref:
        s, pos, ph, cy = (np.asarray(c) for c in zip(*ref))
        idx = _dedup(s.astype(np.int64))
        run.ref_sample = s.astype(np.int64)[idx]
        run.ref_position = pos.astype(float)[idx]
        run.ref_phase = ph.astype(np.int64)[idx]
        run.ref_cycle = cy.astype(np.int64)[idx]
