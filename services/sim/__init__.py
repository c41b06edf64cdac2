"""Simulator: replaces the car. Publishes clock, scan, odom, ground truth and
its status, obeys drive/out and answers pause/resume/reset/obstacle queries
(`node`). Pure modules hold the physics: exact geometry and built-in courses,
occupancy grids and map_server maps, the actuated bicycle model, the LiDAR,
the world with its obstacles, and the simulator that steps them."""
