# The MIT RSS racecar (Traxxas Slash 1/10 chassis).
wheelbase: 0.325          # m, racecar_simulator params.yaml `wheelbase`
max_steering_angle: 0.34  # rad, racecar_simulator `max_steering_angle`
max_speed: 4.0            # m/s, racecar_simulator `max_speed`
length: 0.55              # m, bumper to bumper of the Slash chassis (footprint used for collisions)
width: 0.30               # m, outside of the wheels
rear_axle_to_back: 0.1125 # m, rear overhang: (length - wheelbase) / 2, the chassis is near-symmetric
lidar_x: 0.275            # m ahead of the rear axle, racecar_simulator `scan_distance_to_base_link`
max_acceleration: 3.5     # m/s^2, speeding up: the MIT racecar VESC `max_acceleration` (issue #3; some vesc.yaml copies use 2.5)
max_deceleration: 3.5     # m/s^2, braking: same limit, the VESC smoother applies it both ways
max_steering_rate: 3.2    # rad/s, VESC servo smoother `max_servo_speed` (mit-racecar vesc.yaml)
command_delay: 0.02       # s from a drive command reaching the car to it taking effect: ours, one 75 Hz smoother period plus transport
command_timeout: 0.2       # s of sim time without a drive command before the car brakes to rest at max_deceleration:
                           #   the VESC firmware's app timeout (`timeout_msec`, 1000 ms by default, with a brake current);
                           #   ours is 4 periods of the mux's 0.05 s re-send, so it never fires while the mux is healthy
