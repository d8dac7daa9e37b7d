"""Driver for a real amplifier/encoder board: transports and the ROS node (the wire protocol is xytable_contract.wire)."""
