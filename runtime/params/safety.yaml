# Safety controller. `controller: seed` is the seed report's fixed threshold (section 2.3);
# `controller: predictive` is ours (services/safety/predictive.py). Each policy's tuning is the
# section of its name (services/safety/policies.py registers them).
controller: predictive
stale_timeout: 0.2       # s of sim time without a scan before the car is stopped (fail-safe, every policy's)
# The seed's rule:
seed:
  threshold: 0.5                        # m, smallest T that did not crash at 1 m/s in the seed's Table 2
  front_half_angle: 0.5235987755982988  # rad, 30 deg either side of the front, seed section 2.3
# The predictive rule (ours); the delay and the braking limit come from car.yaml:
predictive:
  margin: 0.25             # m, gap left between the front bumper and the obstacle (target 0.3 +- 0.1)
  latency: 0.01            # s, scan to stop command reaching the car, on top of car.yaml's command_delay
  sweep_step: 0.02         # m, step of the swept footprint along the arc
  release_margin: 0.15     # m, extra clear path needed to release a stop (hysteresis)
  min_hold: 0.5            # s, shortest stop
  max_check_distance: 8.0  # m, longest swept path checked
  # Moving returns (services/safety/moving.py): another car is not a wall. Ours:
  track_moving: true       # predict where a moving return can be until it has stopped; false: a static world
  moving_baseline: 0.1     # s, a return's velocity is its displacement over this: 4 scans at 40 Hz, over which
                           #   a car at 2 m/s moves 0.2 m, seven times the 2.8 cm noise of the gap between two
                           #   returns of lidar_realistic.yaml's 2 cm noise
  moving_min_speed: 0.35   # m/s, an object moves above this: a centroid of n returns of 2 cm noise shifts by
                           #   2.8 cm / sqrt(n) between two scans, 0.28 m/s / sqrt(n) over the baseline, at
                           #   most 0.16 m/s (n >= 3): twice that; and below the 0.5 m/s a follower creeps at
                           #   (wall_follower.yaml min_speed), for a creeping car still closes on ours
  moving_max_speed: 6.0    # m/s, fastest return tracked: above the F1TENTH car's 5 m/s top speed (f1tenth.yaml)
  moving_cluster_gap: 0.15 # m, two neighbouring returns farther apart than this are of two things: four beam
                           #   spacings at the LiDAR's 10 m (0.25 deg), above its 2 cm noise (lidar_realistic.yaml)
  moving_max_extent: 0.8   # m across, the largest thing that moves: a car (0.55 x 0.30 m, car.yaml; F1TENTH's
                           #   0.58 x 0.31) seen whole is 0.63 m corner to corner; larger is a wall
  moving_line_thickness: 0.03 # m, an object thinner than this (its returns' spread across their line) is a line:
                           #   one and a half times lidar_realistic.yaml's 2 cm range noise
  moving_extent_change: 0.1 # m, an object whose size changed more than this over the baseline is being revealed
                           #   or hidden (by a corner, a doorway), not moving: its motion is unknown
  moving_static_tolerance: 0.06 # m, a static surface's returns fall again within this a baseline later: twice the
                           #   2.8 cm noise of the gap between two returns of lidar_realistic.yaml's 2 cm noise, and
                           #   more than the 2.2 cm between two beams at 5 m; an object most of whose returns lie that
                           #   near earlier returns of something else has not moved (services/safety/moving.py)
  moving_sample_step: 0.05 # m, spacing of the places a moving return can be: a sixth of the car's 0.30 m width
  moving_may_hold_speed: true # the other car may not have seen ours yet (pulling out of a side corridor): for as
                           #   long as our stop takes it may hold its speed; false: it brakes as ours would (RSS)
