"""ROS 2 node recording every topic of the rig into one rosbag2 bag (MCAP storage, version 9):
``ros2 run xytable_bag recorder_node --ros-args -p bag_path:=runs/x``. Messages are taken
from raw subscriptions (CDR bytes, never deserialised) and written with
``rosbags.rosbag2.Writer``: metadata.yaml version 9, ros2msg schemas, cdr encoding, offered
QoS profiles and RIHS01 type hashes, as ``ros2 bag record`` writes them.

Batched taking: the subscriptions live on a second node that no executor waits on; every
``poll_period_s`` the recorder takes everything queued on every topic (the per-sample topics
keep 10,000 messages) and writes it in arrival order. One wake-up per poll instead of one per
message is what lets a Python recorder keep up with the 1 kHz rig on two cores. The poll is a
HotPath tick: a composed rig's executor turn (HOUSEKEEPING_S) held lockstep to 400 samples a
turn (``recorder_lag_limit``). Log
times are the arrival times: the DDS reception time (system clock, which the emulator's
realtime sample stamps also use), or with ``log_time: clock`` (lockstep) the sample clock of
the newest /clock message received before the message (what a recorder with ``use_sim_time``
would stamp).

Crash resilience: the MCAP writer keeps its current chunk in memory. The recorder closes the
chunk and flushes the file every ``flush_period_s`` (wall), so a killed recorder loses at most
that much; ``./xytable repair BAG`` rebuilds the index and metadata.yaml from what is on disk.
The run's description (scenario, parameters, seed, version) is written to
``xytable_run.yaml`` in the bag directory at start and into metadata.yaml's custom_data at
the end, so it survives a crash too.
"""
from __future__ import annotations

import json
import os
import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
import yaml
from xytable_common.qos import STREAM_QOS
from xytable_contract.topics import (absolute, CLOCK_TOPIC, CONTROLLER_STATE_TOPIC,
                                     DIAGNOSTICS_TOPIC, ENCODER_TOPIC, RECORDER_PROGRESS_TOPIC)
from xytable_common.hot_path import HOUSEKEEPING_S, HotPath
from xytable_common.node_utils import ConfigError, declare_schema, log_info
from xytable_common.runner import run_node
from xytable_bag.params import RECORDER_NODE, RECORDER_PARAMS
from diagnostic_msgs.msg import DiagnosticArray
from std_msgs.msg import UInt64
from xytable_msgs.msg import EncoderSample

from xytable_bag.cdr_peek import encoder_sample, stamp_ns
from xytable_bag.mcap_write import McapFastWrite
from xytable_bag.rig_io import parse_expect, rosbags_qos, MSG_CLASSES, topic_qos
from xytable_bag.typestore import RIG_TOPICS, rig_typestore
from xytable_contract.codes import HARDWARE_STATUS, RECORDER_PROGRESS_FILE, RUN_INFO_FILE


class RecorderNode(Node):
    """Writes every rig topic to a rosbag2 MCAP bag with bounded loss on a crash."""

    def __init__(self) -> None:
        super().__init__(RECORDER_NODE)
        self.done = False
        self.exit_code = 0
        p = declare_schema(self, RECORDER_PARAMS)
        self._path, self._flush_period, self._linger = p['bag_path'], p['flush_period_s'], p['linger_s']
        poll, compression, info_file, topics = (p['poll_period_s'], p['compression'],
                                                p['run_info_file'], p['topics'])
        self._expect = parse_expect(p['wait_for_publishers'])
        self._check_topics(topics)
        self._open_bag(compression, info_file)
        self._finished_at = None
        self._final_sample = None         # the hardware's last sample, from its 'finished'
        self._last_msg_at = time.monotonic()
        self._subs = {}
        self._ready = False
        self._sim_time = p['log_time'] == 'clock'
        self._clock_ns = 0                 # lockstep: the newest sample clock received
        self._last_progress = -1
        self._progress_at = 0.0            # when progress was last published (monotonic)
        # The data subscriptions are taken in batches (module docstring): no executor spins
        # this node, the poll timer empties its queues.
        self._tap = Node('xytable_recorder_tap', context=self.context,
                         start_parameter_services=False, enable_rosout=False)
        # Lockstep flow control: the emulator does not run more than its recorder_lag_limit
        # samples ahead of this progress report, so no subscription queue overflows.
        self._progress_pub = self.create_publisher(UInt64, RECORDER_PROGRESS_TOPIC,
                                                   STREAM_QOS)
        self._subscribe(topics)
        self._span_ns = [None, None]       # first and last log time written [ns]
        self._last_flush = time.monotonic()
        self._subs_encoder = self._subs.get(absolute(ENCODER_TOPIC))
        self._subs_state = self._subs.get(absolute(CONTROLLER_STATE_TOPIC))
        self._hw_seen, self._hw_gone_at = False, None
        self.hot_path = HotPath(self, housekeeping_s=HOUSEKEEPING_S)
        self.hot_path.every(poll, self._take_all)
        self.create_timer(HOUSEKEEPING_S, self._on_timer,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f'recording {len(topics)} topics to {self._path}')

    def _check_topics(self, topics) -> None:
        """bag_path is new and every topic is one of the rig's."""
        if not self._path:
            raise ConfigError('xytable_recorder: parameter bag_path is empty; set it to a new '
                              'directory, e.g. -p bag_path:=runs/my_run')
        if os.path.exists(self._path):
            raise ConfigError(f'xytable_recorder: bag_path {self._path} exists already; '
                              'choose a new directory (bags are never overwritten)')
        unknown = [t for t in topics if t not in RIG_TOPICS]
        if unknown:
            raise ConfigError(f'xytable_recorder: unknown topics {unknown}; known: {list(RIG_TOPICS)}')

    def _open_bag(self, compression: str, info_file: str) -> None:
        """The MCAP bag and the run's description beside it."""
        self._run_info = {}
        if info_file:
            try:
                with open(info_file, encoding='utf-8') as fh:
                    self._run_info = yaml.safe_load(fh) or {}
            except (OSError, yaml.YAMLError) as exc:
                raise ConfigError(f'xytable_recorder: run_info_file {info_file}: {exc}') from None
        self._writer = Writer(self._path, version=9, storage_plugin=StoragePlugin.MCAP)
        if compression == 'zstd':
            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self._writer.open()
        self._fast_write = McapFastWrite(self._writer)     # rosbags' bytes, less Python
        with open(os.path.join(self._path, RUN_INFO_FILE), 'w', encoding='utf-8') as fh:
            yaml.safe_dump(self._run_info, fh, sort_keys=False)

    def _subscribe(self, topics) -> None:
        """A connection in the bag and a raw subscription (on the tap node) per topic."""
        store = rig_typestore()
        self._conns = {}
        self.counts = {}
        for topic in topics:
            msgtype = RIG_TOPICS[topic]
            qos = topic_qos(topic)
            self._conns[topic] = self._writer.add_connection(
                topic, msgtype, typestore=store, offered_qos_profiles=[rosbags_qos(qos)])
            self.counts[topic] = 0
            self._subs[topic] = self._tap.create_subscription(
                MSG_CLASSES[msgtype], topic, lambda _m: None, qos, raw=True)

    def _take_all(self) -> None:
        """Take every queued message of every topic; write them in arrival order."""
        batch = []
        for topic, sub in self._subs.items():
            handle, msg_type = sub.handle, sub.msg_type
            with handle:
                while True:
                    taken = handle.take_message(msg_type, True)
                    if taken is None:
                        break
                    data, info = taken
                    batch.append((info['received_timestamp'], topic, data))
        if not batch:
            return
        batch.sort(key=lambda item: item[0])
        self._last_msg_at = time.monotonic()
        write, conns, counts = self._fast_write.write, self._conns, self.counts
        encoder = absolute(ENCODER_TOPIC)
        newest = self._last_progress
        for received_ns, topic, data in batch:
            if topic == CLOCK_TOPIC:
                self._clock_ns = stamp_ns(data)
            elif topic == encoder:
                sample, status = encoder_sample(data)
                newest = max(newest, sample)
                if status == EncoderSample.STATUS_FINISHED and self._finished_at is None:
                    # the hardware's end, from its sample stream (its 'finished' diagnostics
                    # may not reach a recorder that matched its /diagnostics late)
                    self._finished_at = time.monotonic()
                    self._final_sample = sample
            log_ns = self._clock_ns if self._sim_time else received_ns
            if self._span_ns[0] is None:
                self._span_ns[0] = log_ns
            write(conns[topic], log_ns, data)
            counts[topic] += 1
            if topic == DIAGNOSTICS_TOPIC and self._finished_at is None:
                for st in deserialize_message(data, DiagnosticArray).status:
                    if st.name == HARDWARE_STATUS and st.message == 'finished':
                        self._finished_at = time.monotonic()
                        last = next((kv.value for kv in st.values if kv.key == 'sample'), '')
                        self._final_sample = int(last) if last.isdigit() else None
        self._span_ns[1] = log_ns
        # Progress for the hardware's flow control and its end of run: the newest encoder
        # sample written (everything that arrived before it is written too).
        if newest > self._last_progress:
            self._last_progress = newest
            self._progress_pub.publish(UInt64(data=newest))
            self._progress_at = time.monotonic()

    def _on_timer(self) -> None:
        now = time.monotonic()
        if not self._ready or self.counts.get(absolute(ENCODER_TOPIC), 0) == 0:
            # Ready once every expected topic has a matched publisher; said (as progress 0)
            # until the first encoder sample arrives, so the emulator cannot miss it.
            self._ready = self._ready or all(
                self._subs[t].get_publisher_count() >= n
                for t, n in self._expect.items() if t in self._subs)
            if self._ready and self._expect:
                self._progress_pub.publish(UInt64(data=0))
        if self._last_progress >= 0 and now - self._progress_at > PROGRESS_REPEAT_S:
            # the same progress again: a lost report would hold a lockstep run (the hardware
            # waits for it) until the writer's next heartbeat (xytable_common.transport)
            self._progress_pub.publish(UInt64(data=self._last_progress))
            self._progress_at = now
        if now - self._last_flush >= self._flush_period:
            self._flush()
            self._last_flush = now
        self._watch_hardware(now)
        # The end: the hardware said it finished, its last sample is written (samples the
        # transport dropped come again only at the writer's next heartbeat: a loaded machine
        # lost the last 262 of a driver run to a recorder that ended 0.5 s after the
        # 'finished' report) and nothing has arrived for linger_s, so the backlog the
        # lockstep flow control allows has been written too. Bounded: FINAL_WAIT_S.
        if self._finished_at is not None and now - self._finished_at >= self._linger \
                and now - self._last_msg_at >= self._linger:
            complete = self._final_sample is None or self._last_progress >= self._final_sample
            # the controller's last samples, if they are still to be repaired, come before its
            # publishers go (runner.deliver waits for them longer than a heartbeat period)
            controller = self._subs_state is not None and self._subs_state.get_publisher_count()
            if (complete and not controller) or now - self._finished_at > FINAL_WAIT_S:
                if not complete:
                    self.get_logger().error(
                        f'the hardware finished at sample {self._final_sample}, the last encoder '
                        f'sample recorded is {self._last_progress}; closing the bag without '
                        f'the rest after {FINAL_WAIT_S:g} s')
                elif controller:
                    self.get_logger().warn(
                        f'{CONTROLLER_STATE_TOPIC} still has a publisher '
                        f'{FINAL_WAIT_S:g} s after the hardware finished; closing the bag')
                self.done = True

    def _watch_hardware(self, now: float) -> None:
        """The end of a run whose FINISHED sample never reached this recorder (it matched
        the hardware late, or the hardware died): the encoder publisher is gone."""
        if self._finished_at is not None or self._subs_encoder is None:
            return
        if self._subs_encoder.get_publisher_count():
            self._hw_seen, self._hw_gone_at = True, None
            return
        if not self._hw_seen:
            return
        self._hw_gone_at = self._hw_gone_at or now
        if now - self._hw_gone_at >= HARDWARE_GONE_S:
            self.get_logger().warn(
                f'the hardware left {ENCODER_TOPIC} {HARDWARE_GONE_S:g} s ago without a '
                f'FINISHED sample here (last encoder sample recorded: {self._last_progress}); '
                'closing the bag')
            self._finished_at = now - self._linger
            self._final_sample = None

    def _flush(self) -> None:
        # rosbags' McapWriter holds a chunk (to 1 MiB): closed here, a crash loses one period
        storage = self._writer.storage
        if storage is not None and storage.chunk.bio.tell():
            storage.close_chunk()
            storage.bio.flush()
            self._write_progress(closed=False)

    def _write_progress(self, closed: bool) -> None:
        """RECORDER_PROGRESS_FILE: what is on disk now (replaced atomically)."""
        path = os.path.join(self._path, RECORDER_PROGRESS_FILE)
        doc = {'closed': closed, 'written_at_unix_s': round(time.time(), 3),
               'log_time_ns': list(self._span_ns), 'messages': dict(self.counts)}
        with open(path + '.tmp', 'w', encoding='utf-8') as fh:
            yaml.safe_dump(doc, fh, sort_keys=False)
        os.replace(path + '.tmp', path)

    def safe_stop(self) -> None:
        """Close the bag: write the summary, metadata.yaml and the run's custom data."""
        try:
            self._take_all()          # what arrived since the last poll
        except Exception as exc:  # noqa: BLE001 - a context already shut down: keep closing
            log_info(self, f'last messages not taken: {exc}')
        for key, value in self._run_info.items():
            self._writer.set_custom_data(str(key), value if isinstance(value, str)
                                         else json.dumps(value))
        self._writer.close()
        self._write_progress(closed=True)
        self._tap.destroy_node()
        total = sum(self.counts.values())
        log_info(self, f'bag {self._path} closed: {total} messages')


FINAL_WAIT_S = 10.0     # how long the recorder waits for the hardware's last sample [s]
PROGRESS_REPEAT_S = 0.1  # an unchanged progress report is sent again this often [s]
# An unsupervised graph (ros2 run): a hardware whose table/encoder publisher has been gone
# this long without a FINISHED sample that reached the recorder has ended (or died); the
# controller reports a silent hardware after its hardware_timeout_s (1 s), recorded first.
HARDWARE_GONE_S = 5.0


def main(args=None) -> int:
    """Entry point of ``ros2 run xytable_bag recorder_node``. Always the SingleThreadedExecutor
    (not XYTABLE_EXECUTOR=events): with the EventsExecutor a reproduction of 30 runs once lost
    the later messages of the two low-rate topics (reference chunks, diagnostics)."""
    return run_node(RecorderNode, args, executor_kind='single')


if __name__ == '__main__':
    raise SystemExit(main())
