# A car pulling out of a side corridor (builtin:junction): car1 drives down the main corridor at 2 m/s,
# 1 m off its right wall; car2 comes down the side corridor on its left wall at 1 m/s and turns left
# round the corner into the main corridor, 1.25 m off its far wall: into car1's lane (1.25 m from the
# other wall), just before car1 gets there. Neither sees the other before the junction; neither may
# touch the other.
map: builtin:junction
time_limit: 12
seed: 0
cars:
  - name: car1
    start: {x: 2.0, y: 1.0, yaw: 0.0}
    follower: {side: -1, velocity: 2.0, desired_distance: 1.0}
  - name: car2
    start: {x: 13.5, y: 7.0, yaw: -1.5707963267948966}
    follower: {side: 1, velocity: 1.0, desired_distance: 1.25}
