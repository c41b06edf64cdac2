# Which look-ahead growth and which cornering limit follow the walls of every building best at 3 and
# 4 m/s, without a collision or being stuck? Nine trials, a grid of three by three round today's
# defaults; each trial the buildings suite (Levine Hall, the loop, the dead end, two generated floors,
# both walls: 10 routes) at both speeds, 20 runs of the whole stack in lockstep, judged as
# `racecar experiment buildings` judges them: mean |e| on corridor samples.
#   racecar sweep sweeps/buildings_pursuit.yaml --out out/sweep-buildings
scenarios:
  buildings: {controller: pursuit}   # all five maps
  velocities: [3.0, 4.0]
parameters:
  wall_follower.pursuit.lookahead_time: {values: [0.25, 0.31, 0.4]}            # today's 0.31 in the middle
  wall_follower.pursuit.max_lateral_acceleration: {values: [3.5, 4.7, 6.0]}    # today's 4.7 in the middle
objective:
  metric: mean_abs_error_m
  mode: min
  collision_penalty: 1.0      # m: a collided run counts as a metre of error more
  stuck_penalty: 1.0          # m: a run stuck (no progress for 5 s, or short of its end zone) likewise
search: grid
cpus_per_trial: 1.0
