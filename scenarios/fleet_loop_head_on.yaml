# Two cars head-on on the loop's straight, on one line: car1 follows the right wall eastwards, car2 the
# same wall (its left) westwards, both at 2 m/s, 11 m apart. A static world's stop would leave no room
# for the other car's own stop; each car's safety tracks the other as a moving return and stops short
# of where it can be until it has stopped (docs/operating/fleet.md, "Safety against a moving car").
map: builtin:loop
time_limit: 8
seed: 0
cars:
  - name: car1
    start: {x: 2.0, y: 1.0, yaw: 0.0}
    follower: {side: -1, velocity: 2.0, desired_distance: 1.0}
  - name: car2
    start: {x: 14.0, y: 1.0, yaw: 3.141592653589793}
    follower: {side: 1, velocity: 2.0, desired_distance: 1.0}
