# The follow-up of buildings_pursuit.yaml, whose best set (0.25 s, 3.5 m/s^2) lay on its box's lower
# corner: does the error keep falling below it? Six trials, the same buildings suite at 3 and 4 m/s;
# (0.25, 3.5) again, which must give the first sweep's figures to the bit.
#   racecar sweep sweeps/buildings_pursuit_edge.yaml --out out/sweep-buildings-edge
scenarios:
  buildings: {controller: pursuit}
  velocities: [3.0, 4.0]
parameters:
  wall_follower.pursuit.lookahead_time: {values: [0.15, 0.2, 0.25]}
  wall_follower.pursuit.max_lateral_acceleration: {values: [2.5, 3.5]}
objective:
  metric: mean_abs_error_m
  mode: min
  collision_penalty: 1.0
  stuck_penalty: 1.0
search: grid
cpus_per_trial: 1.0
