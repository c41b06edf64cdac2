# Wall estimate of the seed report (MIT RSS Lab 3, team 9), section 2.2.
window_near: -0.39269908169872414  # rad, -pi/8: seed Fig. 2 (left wall; mirrored for the right)
window_far: 1.1780972450961724     # rad, 3pi/8: seed Fig. 2
max_fit_range: 3.0                 # m, ours: drops distant returns (corridor ends) from the fit; the seed does not say
min_points: 10                     # beams needed for a fit, ours
front_half_angle: 0.5235987755982988  # rad, 30 deg: the seed's front cone (section 2.3)
