# The smallest real sweep: two values of the look-ahead's growth on one pass of the U-course at
# 2 m/s; what tests/sweep/test_sweep.py runs (twice: the same trials, the same figures).
scenarios:
  files: [../scenarios/u_course_right_2mps.yaml]
parameters:
  wall_follower.pursuit.lookahead_time: {values: [0.25, 0.4]}
objective:
  metric: mean_abs_error_m
search: grid
cpus_per_trial: 1.0
