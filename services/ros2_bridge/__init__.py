"""ROS 2 bridge: the stack against a real ROS 2 racecar whose topics reach Zenoh through
zenoh-bridge-ros2dds or rmw_zenoh (`layout`, keys and type hashes). The car's CDR
`sensor_msgs/msg/LaserScan`, `nav_msgs/msg/Odometry` and optional `rosgraph_msgs/msg/Clock`
become our `scan`, `odom` and `clock`; our `drive/out` becomes an
`ackermann_msgs/msg/AckermannDriveStamped` on the car's input topic (`convert`, pure, through
`cdr`, rosbags' serializers). `node` refuses to start if a CDR publisher is on one of our JSON keys."""
