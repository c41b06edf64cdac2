# fleet_loop_overtake.yaml at 3.5 m/s closing: car1 at 4 m/s passes car2 at 0.5 m/s, each 0.7 m off
# its own wall of the 2.5 m corridor (0.8 m between their sides).
map: builtin:loop
time_limit: 12
seed: 0
cars:
  - name: car1
    start: {x: 2.0, y: 1.8, yaw: 0.0}
    follower: {side: 1, velocity: 4.0, desired_distance: 0.7}
  - name: car2
    start: {x: 6.0, y: 0.7, yaw: 0.0}
    follower: {side: -1, velocity: 0.5, desired_distance: 0.7}
