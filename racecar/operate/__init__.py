"""Operating a running car from anywhere: echo, keys and nodes, param, teleop, the monitor's dashboard."""
