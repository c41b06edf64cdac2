# Simulator settings.
physics_dt: 0.005       # s, 200 Hz physics step; the LiDAR period (1/40 s) must be a whole number of steps
clock_period: 0.01      # s, `clock` is published every 10 ms of sim time (ours; the mux's timeouts need no finer)
map: builtin:u_course   # builtin:NAME (services/sim/courses.py) or a ROS map_server YAML file
map_view_resolution: 0.05  # m per cell of `sim/map` for a course of wall segments (map_server maps' usual 5 cm, as levine.yaml)
demo_map: builtin:loop  # what `racecar up` and docker-compose.yml drive on: a closed ring, so the demo never ends
time_scale: 1.0         # sim seconds per wall second
truth_fan_beams: 721    # noise-free rays over each half-plane for the true wall distance (0.25 deg)
max_lag: 0.25           # wall s the sim may fall behind its schedule before it gives up catching up (counted as an overrun)
clock: realtime         # realtime: physics steps on the wall clock at time_scale (the car's world: faults, latency,
                        #   a human driving); lockstep: each scan waits for the control loop's answer, then physics
                        #   runs on as fast as the CPUs allow: the same run gives the same answer (lockstep.yaml)
