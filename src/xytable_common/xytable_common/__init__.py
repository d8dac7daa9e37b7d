"""Helpers shared by the xytable nodes (rclpy side only; the numerical cores do not use them)."""
