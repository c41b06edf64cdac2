# Overtaking on the loop's 2.5 m corridor: car2 drives at 1 m/s 0.7 m off the outer (right) wall, car1
# at 3 m/s 0.7 m off the block (its left wall), 4 m behind it, and passes it on the straight with
# 0.8 m between their sides (a closing speed of 2 m/s). Its safety controller must let it pass a car
# that is beside its path, not in it, and neither may touch the other.
map: builtin:loop
time_limit: 12
seed: 0
cars:
  - name: car1
    start: {x: 2.0, y: 1.8, yaw: 0.0}
    follower: {side: 1, velocity: 3.0, desired_distance: 0.7}
  - name: car2
    start: {x: 6.0, y: 0.7, yaw: 0.0}
    follower: {side: -1, velocity: 1.0, desired_distance: 0.7}
