# The ros2_bridge service (services/ros2_bridge): how it reaches a ROS 2 car over Zenoh. The packaged
# values are the MIT RSS racecar's; a car file (runtime/params/cars/NAME.yaml, `racecar up --car NAME`)
# changes what differs.
layout: bridge                 # bridge: zenoh-bridge-ros2dds runs on the car (a topic /scan is the key `scan`,
                               #   CDR payload); rmw_zenoh: the car's nodes run ROS 2's Zenoh middleware (keys
                               #   <domain>/<topic>/<type>/<type hash>, ros2/rmw_zenoh docs/design.md)
bridge_prefix: ros2            # ours: run zenoh-bridge-ros2dds with the Zenoh `namespace: "ros2"`, so its `scan` is
                               #   `ros2/scan` and never our JSON `scan` (our JSON and the car's CDR would meet on one key)
domain_id: 0                   # ROS_DOMAIN_ID, ROS 2's default 0; rmw_zenoh puts it first in every key
distro: jazzy                  # the car's ROS 2 distribution: message definitions and type hashes (REP 2011: Iron
                               #   and later; rmw_zenoh on Humble keys `TypeHashNotSupported` instead)
scan_topic: /scan              # urg_node's LaserScan (MIT RSS lab handouts: wall_follower's `scan_topic`)
odom_topic: /vesc/odom         # vesc_to_odom under the MIT racecar's `vesc` namespace
clock_topic: null              # a real car runs on its system clock; /clock when its nodes use sim time
drive_topic: /vesc/high_level/input/nav_0  # MIT RSS wall_follower's `drive_topic`: the car's own high-level mux
                               #   input, below its teleop and safety inputs, so the car's mux and safety stay in charge
drive_frame_id: base_link      # REP 105: a command is in the car's body frame
odom_wheelbase: 0.25           # m, the `wheelbase` vesc_to_odom computes angular velocity with (mit-racecar/racecar
                               #   config/racecar-v2/vesc.yaml `wheelbase: .25`), not the true 0.325: steering is
                               #   recovered from odometry as atan(odom_wheelbase * yaw rate / speed)
steering_min_speed: 0.1        # m/s, ours: below it yaw rate / speed says nothing of the steering, which is held
guard_window: 0.5              # s, ours: how long the start-up check listens on our JSON keys for a CDR publisher
clock_period: 0.01             # s, our `clock` every 10 ms of the car's time, as sim.yaml's clock_period
clock_window: 2.0              # s, ours: without /clock, the car's time is the latest stamp plus the least delay
                               #   seen over this window of arrivals
