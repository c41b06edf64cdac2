# Wall follower. `controller: seed` is the seed report's PD law, unchanged (section 2.2);
# `controller: pursuit` is ours (services/wall_follower/pursuit.py). A follower's tuning is the
# section of its name (services/wall_follower/followers.py registers them).
controller: pursuit
side: -1                # +1 follow the left wall, -1 the right (MIT wall_follower params.yaml default -1)
velocity: 1.0           # m/s, MIT wall_follower default; the seed tested 1.0..2.0
desired_distance: 1.0   # m, MIT wall_follower default
# The seed's gains:
kp: 1.0                 # seed: K_p = 1.0
kd: 0.5                 # seed: K_d = 0.5 (weights the wall slope)
ki: 0.0                 # seed: K_i = 0, "found to hinder performance"
# The pursuit controller's tuning (ours: a random search on the U-course in the in-process
# closed loop, racecar/evaluation/closed_loop.py, at 1, 1.5, 2, 3 and 4 m/s):
pursuit:
  lookahead_min: 0.56              # m, shortest look-ahead
  lookahead_time: 0.31             # s, look-ahead grows with speed: L = max(lookahead_min, lookahead_time * v)
  processing_latency: 0.01         # s, scan to command on the bus, added to the car's command_delay for the prediction
  corner_range: 6.0                # m, a wall ahead closer than this is planned around
  max_lateral_acceleration: 4.7    # m/s^2, speed cap on curves: v <= sqrt(a / curvature)
  planning_deceleration: 2.9       # m/s^2, the braking curve the speed plan follows into a corner or toward what is ahead:
                                   #   below car.yaml's 3.5 limit, so the speed loop keeps up with it
  clearance_margin: 0.1            # m of free travel kept beyond what the safety controller needs at the next scan
                                   #   (services/wall_follower/speed_plan.py): the sweep between two of perception's
                                   #   steering commands, and the steering still turning at the next scan
  scan_latency: 0.025              # s from a scan's stamp to its arrival, driven before the plan can act: the UST-10LX's
                                   #   (urg_node stamps a scan at its first beam, the last comes a sweep later; lidar_realistic.yaml)
  steering_band: 0.03              # rad either side of the steering commanded whose sweeps bound the speed too: the
                                   #   pursuit's command wavers by about this much from scan to scan on a straight
  max_steering_aside: 0.2          # rad, the most the braking limit turns the steering from the pursuit's, where the car
                                   #   cannot brake for the sweep of the steering the pursuit asks: the command jumps by
                                   #   up to 0.16 rad when the lane does (a narrow corridor's centre to the wall's lane, Levine)
  stop_margin: 0.3                 # m, free distance kept ahead of the front bumper when perception sweeps no path
                                   #   (an estimate without path_clearance: the car-wide lane straight ahead instead)
  min_speed: 0.5                   # m/s, slowest the caps may make the car (unless a wall is right ahead)
  blind_speed: 1.0                 # m/s, speed when no wall is seen at all
  fillet_radius: 1.0               # m, radius of the planned arc round a concave corner (>= the 0.92 m minimum turning radius, 0.325/tan(0.34))
  apex_shift: 0.09                 # m, the arc is moved this far toward the corner, so it cuts in less (0.146 * radius evens the error)
  apex_blend: 0.9                  # m, length of the ramp from the offset line onto the moved arc (no jump in the path)
  path_step: 0.05                  # m, spacing of the planned path's points
  path_length: 6.0                 # m, how far the path is planned past the car (and past a corner)
  parallel_tolerance: 0.26         # rad, 15 deg: two walls this parallel form a corridor (for centring)
  span_margin: 0.3                 # m, a wall ahead counts as a corner only if it reaches this close to the path line
  obstacle_braking: true           # the braking limit: slow down for what is ahead (off: hold the speed, leave it to the safety controller)
  min_wall_length: 0.6             # m, a wall ahead shorter than this (a cone, a post) is not planned around
  # Where the followed wall ends (the corner of a block, a side corridor), the path wraps round its end:
  min_opening_width: 1.3           # m, narrower openings are passed by: doorways are 0.7-1.2 m (the buildings suite's), and a 90-degree
                                   #   turn round the end needs the 0.92 m turning radius + half the car (0.15) + margin
  min_opening_depth: 1.8           # m, shallower ones too: the quarter turn round the end (0.92 m radius) and the car's
                                   #   0.45 m front overhang need it, with the 0.3 m stop margin (Levine's 0.9 m recess is passed by)
  bridge_tolerance: 0.3            # m: past an opening it does not turn into, the car holds the wall's line while the fit lies
                                   #   further than this behind it (a recess's back wall, a room behind a door is not the wall)
  dead_end_margin: 0.6             # m: a corner whose far-side wall runs to within this of the wall ahead is a dead end
                                   #   (under the car's 0.92 m turning radius: no fillet fits)
  opening_view_fraction: 0.6       # an opening whose depth is this much of what its gap lets the beams see from here
                                   #   (d w / s) may run deeper (a deep side corridor measures 0.72-0.82 of it on Levine,
                                   #   a 0.9 m recess falls under 0.6 by 0.9 m before it)
  wrap_radius_factor: 1.05         # the wrap's radius is at least the car's 0.92 m turning radius times this
  wrap_range: 3.0                  # m, an opening whose wall ends further ahead than this is not planned for yet
  wrap_hold: 0.1                   # s a wrap lost mid-turn goes on along its arc (under the braking limit): a generated
                                   #   floor's junction flickers to a dead end for up to 3 scans (75 ms) mid-turn
# Never stuck (services/wall_follower/recovery.py), for both controllers, ours:
recovery:
  stuck_time: 2.0                  # s without progress that is being stuck (the issue's bound is 5 s of no progress)
  progress_distance: 0.25          # m of odometry in stuck_time that is progress (less than half the car's length)
  watch_gap: 0.2                   # s between two estimates past which the watch starts over: the car stopped for want
                                   #   of eyes (perception out; mux.yaml's nav timeout, 0.2 s), it was not stuck
  stopped_speed: 0.05              # m/s, slower is at rest
  dead_end_clearance: 0.6          # m: stopped with no forward arc freer than this is a dead end, turned out of at once
  speed: 0.5                       # m/s of the manoeuvre's legs, the seed's slowest test speed halved
  leg_length: 1.0                  # m, longest leg of a multi-point turn (the local map's reverse horizon is 1.2)
  stop_clearance: 0.25             # m of free arc left when a forward leg ends: with the local map's 0.1 m margin, 0.35 m
                                   #   of gap, more than the 0.31 m the predictive safety needs to stop from 0.5 m/s
  reverse_stop_clearance: 0.1      # m left when a reverse leg ends (0.2 m of gap with the margin; no safety stop backs it)
  min_turn: 0.3                    # rad the car must have turned before the way ahead counts as the way out
  escape_clearance: 1.5            # m free straight ahead that ends the turn
  max_legs: 12                     # legs before giving the follower another try
