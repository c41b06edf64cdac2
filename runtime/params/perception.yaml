# Wall estimate of the seed report (MIT RSS Lab 3, team 9), section 2.2.
window_near: -0.39269908169872414  # rad, -pi/8: seed Fig. 2 (left wall; mirrored for the right)
window_far: 1.1780972450961724     # rad, 3pi/8: seed Fig. 2
max_fit_range: 3.0                 # m, ours: drops distant returns (corridor ends) from the fit; the seed does not say
min_points: 10                     # beams needed for a fit, ours
front_half_angle: 0.5235987755982988  # rad, 30 deg: the seed's front cone (section 2.3)
# Robust fit (services/perception/robust_fit.py), ours:
robust_side_window: [0.17453292519943295, 2.9670597283903604]  # rad, 10..170 deg on the left (mirrored): the whole side
robust_max_range: 4.0          # m, side-wall points used
robust_front_half_angle: 1.0471975511965976  # rad, 60 deg either side of the heading for the front wall
robust_front_range: 8.0        # m, front-wall points used
max_side_angle: 0.7853981633974483  # rad, 45 deg: a side wall runs within this of the heading, a front wall beyond
inlier_distance: 0.05          # m, 5 sigma of the LiDAR's 1 cm noise
ransac_pair_gap: 8             # beams between the two points of a hypothesis (2 deg at 0.25 deg per beam)
ransac_stride: 4               # a hypothesis starts at every 4th point, and hypotheses are scored on every 4th point
segment_gap: 0.3              # m, inliers further apart than this along a line belong to different wall segments
free_ahead_half_width: 0.2     # m, half the width of the lane ahead whose free length is reported (car 0.15 + 5 cm)
# Openings past a side wall's end (services/perception/openings.py), ours:
opening_step: 0.05             # m, a return this far past the end is where the wall may resume (one map pixel)
opening_check_length: 3.0      # m, longest opening measured (wider ones read 3.0): more than any doorway or corridor
opening_tolerance: 0.25            # m, a beam passes the line if it returns this much behind it: a wall stepped back less (a pilaster, a
                                #   recess like Levine's 0.13 m one) is the same wall, not an opening
# The local map (services/perception/local_map.py), ours: recent scans at their odometry poses, for
# the free travel along steering arcs that slow manoeuvres (turning round, backing out) need.
local_map:
  keyframes: 30                # scans kept: 6 m of travel at the spacing below, more than a multi-point turn covers
  keyframe_spacing: 0.2        # m travelled between kept scans
  keyframe_turn: 0.2           # rad turned between kept scans
  arcs: 7                      # steering arcs, evenly from full left to full right lock (car.yaml max_steering_angle)
  forward_horizon: 2.0         # m of forward travel checked
  reverse_horizon: 1.2         # m of reverse travel checked: a multi-point turn's leg
  step: 0.1                    # m between checked poses along an arc (the outline is grown by the margin, so no gap)
  margin: 0.1                  # m the footprint is grown by (a third of the UST-10LX's +-40 mm times 2, and drift)
  outline_spacing: 0.15        # m between checked points on the footprint's outline (thinner than a post or wall with the margin)
  tolerance: 0.08              # m, a beam passes a point if it returns this much beyond it, hits it if within (2x the
                               #   realistic noise's 2 sigma)
  contact_tolerance: 0.04      # m, the same for the car's own footprint, once it stands within the margin of something:
                               #   the realistic noise's 2 sigma
  max_speed: 0.75              # m/s, the arcs are computed only below this speed: stops and the manoeuvres' legs
                               #   (wall_follower.yaml recovery speed 0.5), not the 1 m/s cruise, which never reads them
                               #   (they were 7.5 ms a scan there: benchmarks.pipeline); scans are kept always
# The free travel per steering command (services/perception/path_clearance.py), ours: the wall
# follower plans its speed on it, swept as the predictive safety controller sweeps (runtime/swept.py).
path_clearance:
  steerings: 17                # steering commands, evenly from full right to full left lock: 0.0425 rad apart at
                               #   car.yaml's 0.34, half the 0.08 rad the servo turns in a scan (3.2 rad/s, 40 Hz)
  horizon: 5.0                 # m of travel checked: more than the 3.3 m the follower's braking limit needs at the
                               #   4 m/s top speed (services/wall_follower/speed_plan.py)
  step: 0.02                   # m between swept poses: safety.yaml's sweep_step, so both see the same contact
