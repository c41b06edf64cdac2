# PD wall follower of the seed report, section 2.2.
side: -1                # +1 follow the left wall, -1 the right (MIT wall_follower params.yaml default -1)
velocity: 1.0           # m/s, MIT wall_follower default; the seed tested 1.0..2.0
desired_distance: 1.0   # m, MIT wall_follower default
kp: 1.0                 # seed: K_p = 1.0
kd: 0.5                 # seed: K_d = 0.5 (weights the wall slope)
ki: 0.0                 # seed: K_i = 0, "found to hinder performance"
