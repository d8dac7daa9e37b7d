"""The driver's typed parameter schema (pure: no rclpy): the hardware contract's parameters
(shared with the emulator, so one parameter file serves both; those the board owns, such as
``lockstep_timeout_s``, are accepted and passed over) and the link to the board."""
from __future__ import annotations

from xytable_contract.params import HARDWARE_PARAMS, Param

DRIVER_PARAMS: list[Param] = [
    Param('port', '', 'board port: /dev/ttyUSB0, a pty path, or udp:HOST:PORT'),
    Param('baud', 921600, 'serial baud rate', 1200, 12_000_000),
    Param('board_timeout_s', 0.5, 'board silent this long (wall) -> fault [s]', 0.01, 60.0),
    Param('handshake_timeout_s', 10.0, 'configure: wait this long for the board\'s HELLO on the '
          'opened port (wall) [s]', 0.1, 600.0),
]


def driver_schema() -> list[Param]:
    """Every parameter of the driver node."""
    return [*HARDWARE_PARAMS, *DRIVER_PARAMS]
