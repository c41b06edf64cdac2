"""Priority mux: forwards the highest-priority drive input that is still
valid to drive/out, with its status on mux/status (`node`), like the MIT
racecar's ackermann_cmd_mux. Inputs are named, keyed, prioritised and timed
out per mux.yaml (`arbiter`, pure); with none valid it commands a stop."""
