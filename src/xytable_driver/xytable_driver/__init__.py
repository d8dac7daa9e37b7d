"""Driver for a real amplifier/encoder board (wire protocol, transports, ROS node) and an emulated board."""
