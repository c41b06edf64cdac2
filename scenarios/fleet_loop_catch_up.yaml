# Two cars on the loop, on the same (right) wall: car1 at 2 m/s starts 4 m behind car2 at 1.5 m/s and
# catches up. Each car runs its own stack under its name (car1/scan, car2/drive/out, ...); each one's
# LiDAR sees the other's body. Its safety controller must keep car1 off car2's bumper.
map: builtin:loop
time_limit: 20
seed: 0
cars:
  - name: car1
    start: {x: 2.0, y: 1.0, yaw: 0.0}
    follower: {side: -1, velocity: 2.0, desired_distance: 1.0}
  - name: car2
    start: {x: 6.0, y: 1.0, yaw: 0.0}
    follower: {side: -1, velocity: 1.5, desired_distance: 1.0}
