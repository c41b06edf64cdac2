# fleet_loop_head_on.yaml at a quarter of its closing speed: both cars at 0.5 m/s (1 m/s closing),
# 11 m apart on one line. At this speed the follower's own braking for the free distance ahead may
# stop a car before its safety controller must.
map: builtin:loop
time_limit: 20
seed: 0
cars:
  - name: car1
    start: {x: 2.0, y: 1.0, yaw: 0.0}
    follower: {side: -1, velocity: 0.5, desired_distance: 1.0}
  - name: car2
    start: {x: 14.0, y: 1.0, yaw: 3.141592653589793}
    follower: {side: 1, velocity: 0.5, desired_distance: 1.0}
