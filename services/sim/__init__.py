"""Simulator: replaces the car. Pure modules (geometry, courses, vehicle,
lidar, simulator) hold the physics; `node` wires them to the bus."""
