"""Priority mux: forwards the highest-priority drive input that is still
valid (`arbiter`, pure) to drive/out (`node`), like the MIT racecar's
ackermann_cmd_mux."""
