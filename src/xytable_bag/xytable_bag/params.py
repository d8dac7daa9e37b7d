"""The recorder's typed parameter schema (pure: no rclpy)."""
from __future__ import annotations

from xytable_contract.params import Param
from xytable_contract.topics import RIG_TOPIC_TYPES

RECORDER_NODE = 'xytable_recorder'

RECORDER_PARAMS: list[Param] = [
    Param('bag_path', '', 'bag directory to create (must not exist)'),
    Param('flush_period_s', 0.25, 'close the MCAP chunk and flush this often (wall) [s]',
          0.01, 60.0),
    Param('poll_period_s', 0.01, 'take and write every queued message this often (wall) [s]',
          0.001, 1.0),
    Param('linger_s', 0.5, 'after the hardware finished, stop once no message came for this '
          'long [s]', 0.0, 60.0),
    Param('compression', 'none', 'MCAP chunk compression', choices=('none', 'zstd')),
    Param('run_info_file', '', 'YAML describing the run ("" = none)'),
    Param('topics', list(RIG_TOPIC_TYPES), 'topics to record'),
    Param('wait_for_publishers', [''], 'topics that must have matched publishers before the '
          'recorder reports ready: TOPIC or TOPIC=COUNT'),
    Param('log_time', 'arrival', 'log time of each message: arrival (DDS reception, system '
          'clock) | clock (the newest /clock sample time received)', choices=('arrival', 'clock')),
]

LIVE_NODE = 'xytable_live'

# The live view (live_node): a Foxglove WebSocket server of the rig's topics.
LIVE_PARAMS: list[Param] = [
    Param('host', '127.0.0.1', 'address to serve on (127.0.0.1: this host only; 0.0.0.0: every '
          'interface, see docs/security.md)'),
    Param('port', 8765, 'TCP port of the Foxglove WebSocket server', 1, 65535),
    Param('topics', list(RIG_TOPIC_TYPES), 'topics to serve'),
    Param('linger_s', 1.0, 'after the hardware finished, serve this long (wall) [s]', 0.0, 600.0),
]
