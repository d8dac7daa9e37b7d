"""The cores in closed loop without ROS (headless), and their compiled copy (headless_jit),
bit-identical to them."""
