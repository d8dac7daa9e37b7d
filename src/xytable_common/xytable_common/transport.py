"""The DDS transport settings of every xytable process: the packaged Fast DDS profile
(``fastdds_profile.xml``: reliable writers heartbeat every 50 ms and do not answer a NACK
within 10 ms of a sample's sending), applied before ``rclpy.init`` unless the user names a
profile file of their own.

Why: Fast DDS's reliable writer announces its samples every 3 s by default. A sample lost at
the transport is sent again only after that announcement, and a writer that waits for its
readers' acknowledgements (``Publisher.wait_for_all_acked``, before a node that is done is
destroyed, so that the recorder has its last messages) waits for it too: up to 3 s a
publisher, 50 ms with this profile. And with Fast DDS's nack suppression of 0 a writer
starts a timer event for every sample it sends, which wakes its event thread: at 1 kHz 2.6 %
of a core of the controller's process went to that thread, 0.9 % with 10 ms (a sample is
only repeated at a NACK that comes after those 10 ms: at the next heartbeat).

Under ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (what ``./xytable`` exports) the process
gets ``fastdds_localhost.xml`` instead: the same writers' times, and a participant on
loopback UDP only, with LOCALHOST's reach; the range becomes ``SYSTEM_DEFAULT`` in the
process's environment, so that rmw_fastrtps takes the profile's transports instead of its
own shared memory. Why: a process joining the graph (``ros2 param set``, a lifecycle client,
``ros2 topic echo``) made Fast DDS open its shared-memory port from the discovery thread,
under the participant's lock for sending, while it waited for the new process to answer; the
hardware's encoder publish waited behind that lock (measured: the hardware stopped sampling
for 335 ms, the run tripped). ``ROS_STATIC_PEERS`` set, or another range, keeps rmw_fastrtps'
own transports with ``fastdds_profile.xml``.
"""
from __future__ import annotations

import os
from pathlib import Path

PROFILE_ENV = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')
PROFILE_FILE = Path(__file__).with_name('fastdds_profile.xml')
LOCALHOST_PROFILE_FILE = Path(__file__).with_name('fastdds_localhost.xml')
RANGE_ENV = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
HEARTBEAT_PERIOD_S = 0.05     # the profile's reliable-writer heartbeat period [s]
NACK_SUPPRESSION_S = 0.01     # the profile's reliable-writer nack suppression [s]


def use_transport_profile(environ=os.environ) -> str | None:
    """Point Fast DDS at the packaged profile (in ``environ``, before ``rclpy.init``; child
    processes inherit it); the path set, or None when the user's own profile stays. Under
    LOCALHOST (and no static peers) the loopback profile, with the range SYSTEM_DEFAULT."""
    if any(environ.get(name) for name in PROFILE_ENV):
        return None
    localhost = (environ.get(RANGE_ENV, '').strip().upper() == 'LOCALHOST'
                 and not environ.get('ROS_STATIC_PEERS'))
    path = LOCALHOST_PROFILE_FILE if localhost else PROFILE_FILE
    if not path.is_file():
        raise FileNotFoundError(f'{path} is missing: reinstall xytable_common '
                                '(./xytable test or ./xytable run rebuilds the workspace)')
    for name in PROFILE_ENV:
        environ[name] = str(path)
    if localhost:
        environ[RANGE_ENV] = 'SYSTEM_DEFAULT'
    return str(path)
