# Which look-ahead (its floor and its growth with speed) follows the U-course's outer wall best at
# 3 and 4 m/s, without a collision? Nine trials: a grid of three by three, each trial the seed's U-course
# pass at both speeds through the whole stack in lockstep (racecar sweep sweeps/pursuit_lookahead.yaml).
scenarios:
  files: [../scenarios/u_course_right.yaml]
  velocities: [3.0, 4.0]
parameters:
  wall_follower.pursuit.lookahead_min: {values: [0.45, 0.56, 0.7]}   # today's 0.56 in the middle
  wall_follower.pursuit.lookahead_time: {values: [0.25, 0.31, 0.4]}  # today's 0.31 in the middle
objective:
  metric: mean_abs_error_m
  mode: min
  collision_penalty: 1.0      # m: a collided run counts as a metre of error more
  stuck_penalty: 1.0          # m: a run that never reached the end zone likewise
search: grid
cpus_per_trial: 1.0
