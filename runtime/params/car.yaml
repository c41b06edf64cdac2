# The MIT RSS racecar (Traxxas Slash 1/10 chassis).
wheelbase: 0.325          # m, racecar_simulator params.yaml `wheelbase`
max_steering_angle: 0.34  # rad, racecar_simulator `max_steering_angle`
max_speed: 4.0            # m/s, racecar_simulator `max_speed`
length: 0.55              # m, bumper to bumper of the Slash chassis (footprint used for collisions)
width: 0.30               # m, outside of the wheels
rear_axle_to_back: 0.1125 # m, rear overhang: (length - wheelbase) / 2, the chassis is near-symmetric
lidar_x: 0.275            # m ahead of the rear axle, racecar_simulator `scan_distance_to_base_link`
max_acceleration: 3.5     # m/s^2, speeding up: the MIT racecar VESC `max_acceleration` (some vesc.yaml copies use 2.5)
max_deceleration: 3.5     # m/s^2, braking: same limit, the VESC smoother applies it both ways
max_steering_rate: 3.2    # rad/s, VESC servo smoother `max_servo_speed` (mit-racecar vesc.yaml)
speed_loop_gain: 10.0     # the VESC speed loop as f1tenth_gym models it (f110_env pid()): acceleration =
                          #   gain * max_acceleration / max_speed * (target - speed), held to max_acceleration
                          #   (speeding up) or max_deceleration (slowing): a first-order lag of time constant
                          #   max_speed / (gain * a) = 0.11 s here below the limit, the limit's ramp above it
speed_to_erpm_gain: 4614.0 # ERPM per m/s, mit-racecar and f1tenth_system vesc.yaml: the VESC is told whole
                          #   ERPM, so the loop has reached its target within 1/4614 m/s
servo_frame_rate: 50.0    # Hz, the VESC firmware's servo output (conf_general.h SERVO_OUT_RATE_HZ): the servo
                          #   takes a new position once a 20 ms frame, so a steering command waits up to a frame
command_delay: 0.02       # s from a drive command reaching the car to it taking effect: ours, one 75 Hz smoother period plus transport
command_timeout: 0.2       # s of sim time without a drive command before the car brakes to rest at max_deceleration:
                           #   the VESC firmware's app timeout (`timeout_msec`, 1000 ms by default, with a brake current);
                           #   ours is 4 periods of the mux's 0.05 s re-send, so it never fires while the mux is healthy
# How the body moves (services/sim/dynamics.py): kinematic (the bicycle above: no slip) or single_track
# (CommonRoad's single-track model with slipping tires, f1tenth_gym's vehicle_dynamics_st).
model: single_track
single_track:
  # The F1TENTH car's published figures (f1tenth_gym f110_env.py `params`): the same Traxxas Slash 4x4
  # chassis as this car; its mass and inertia with a Jetson, a battery and a LiDAR aboard, measured there.
  mass: 3.74                # kg, f1tenth_gym `m`
  yaw_inertia: 0.04712      # kg m^2, f1tenth_gym `I`
  cog_to_front_axle: 0.15625 # m, f1tenth_gym's split lf : lr = 0.15875 : 0.17145, on this car's 0.325 m wheelbase
  cog_to_rear_axle: 0.16875  # m, the rest of the wheelbase
  cog_height: 0.074         # m, f1tenth_gym `h`
  cornering_front: 4.718    # 1/rad, f1tenth_gym `C_Sf`
  cornering_rear: 5.4562    # 1/rad, f1tenth_gym `C_Sr`
  friction: 1.0489          # f1tenth_gym `mu`
  kinematic_below: 0.5      # m/s, f1tenth_gym vehicle_dynamics_st's switch (`if abs(x[3]) < 0.5`; CommonRoad's is 0.1)
