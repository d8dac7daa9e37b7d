"""The xytable project command: scenarios, parameter files, running the node graph, reproduce and bench."""
