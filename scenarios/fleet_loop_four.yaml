# Four cars on the loop, all on the outer (right) wall anticlockwise, a quarter lap apart, at 1 to 2 m/s:
# the faster ones catch up with the slower ones ahead of them. Each car runs its own stack under its
# name; each one's LiDAR sees the others' bodies. Nobody may touch anybody, or a wall.
map: builtin:loop
time_limit: 20
seed: 0
cars:
  - name: car1
    start: {x: 12.0, y: 1.0, yaw: 0.0}                  # the bottom corridor, eastwards: 14 m behind car2
    follower: {side: -1, velocity: 2.0, desired_distance: 1.0}
  - name: car2
    start: {x: 23.0, y: 4.0, yaw: 1.5707963267948966}   # the east corridor, northwards
    follower: {side: -1, velocity: 1.0, desired_distance: 1.0}
  - name: car3
    start: {x: 18.0, y: 11.0, yaw: 3.141592653589793}   # the top corridor, westwards
    follower: {side: -1, velocity: 1.5, desired_distance: 1.0}
  - name: car4
    start: {x: 1.0, y: 8.0, yaw: -1.5707963267948966}   # the west corridor, southwards
    follower: {side: -1, velocity: 2.0, desired_distance: 1.0}
