"""A rosbags typestore for the rig's topics: ROS 2 Jazzy's standard types plus xytable_msgs,
read from the installed .msg files (pure: no rclpy)."""
from __future__ import annotations

import glob
import os

from rosbags.typesys import get_types_from_msg, get_typestore, Stores
from xytable_contract.topics import RIG_TOPIC_TYPES

# topic (relative names resolved at the root namespace) -> message type
RIG_TOPICS = dict(RIG_TOPIC_TYPES)


def msg_dir(package: str = 'xytable_msgs') -> str:
    """Directory holding the package's installed .msg files."""
    from ament_index_python.packages import get_package_share_directory
    return os.path.join(get_package_share_directory(package), 'msg')


def rig_typestore(msg_directory: str | None = None):
    """Jazzy typestore extended with every xytable_msgs type."""
    store = get_typestore(Stores.ROS2_JAZZY)
    directory = msg_directory or msg_dir()
    types = {}
    for path in sorted(glob.glob(os.path.join(directory, '*.msg'))):
        name = f'xytable_msgs/msg/{os.path.splitext(os.path.basename(path))[0]}'
        with open(path, encoding='utf-8') as fh:
            types.update(get_types_from_msg(fh.read(), name))
    if not types:
        raise FileNotFoundError(f'no .msg files in {directory}; is xytable_msgs built?')
    store.register(types)
    return store
