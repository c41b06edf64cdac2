# Head-on at 4 m/s closing, unequally: car1 at 3 m/s into car2 at 1 m/s, 11 m apart on one line. The
# faster car needs most of the room; each car's stop must allow for the other's.
map: builtin:loop
time_limit: 8
seed: 0
cars:
  - name: car1
    start: {x: 2.0, y: 1.0, yaw: 0.0}
    follower: {side: -1, velocity: 3.0, desired_distance: 1.0}
  - name: car2
    start: {x: 14.0, y: 1.0, yaw: 3.141592653589793}
    follower: {side: 1, velocity: 1.0, desired_distance: 1.0}
