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
