"""The xytable hardware contract, free of ROS: what every side of the rig agrees on.

* :mod:`xytable_contract.topics` — topic names (relative, so a namespace moves a whole rig;
  /clock and /diagnostics global) and the absolute names bags use.
* :mod:`xytable_contract.codes` — status codes and the sample-rate range.
* :mod:`xytable_contract.wire` — the framed wire protocol between a driver and a board.

The emulator (xytable_hw_sim), the driver (xytable_driver), the controller (xytable_control),
the bag tools and the analysis import it; none of those imports another's internals. The QoS
profiles need rclpy and live beside it in ``xytable_common.qos``.
"""
