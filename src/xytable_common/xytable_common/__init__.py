"""Helpers shared by the xytable nodes (node_utils, contract: rclpy side; scheduling: pure)."""
