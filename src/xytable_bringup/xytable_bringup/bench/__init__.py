"""The benchmarks: ./xytable bench (suite), its graph runs (runs), its documents (report), the
raw rclpy ping-pong and the wake-up latency probe."""
