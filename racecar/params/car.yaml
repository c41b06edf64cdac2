# The MIT RSS racecar (Traxxas Slash 1/10 chassis).
wheelbase: 0.325          # m, racecar_simulator params.yaml `wheelbase`
max_steering_angle: 0.34  # rad, racecar_simulator `max_steering_angle`
max_speed: 4.0            # m/s, racecar_simulator `max_speed`
length: 0.55              # m, bumper to bumper of the Slash chassis (footprint used for collisions)
width: 0.30               # m, outside of the wheels
rear_axle_to_back: 0.1125 # m, rear overhang: (length - wheelbase) / 2, the chassis is near-symmetric
lidar_x: 0.275            # m ahead of the rear axle, racecar_simulator `scan_distance_to_base_link`
