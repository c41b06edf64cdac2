# Two cars on laps of UPenn Levine Hall's inner block (../maps/levine.yaml), clockwise on the right
# wall, realistic LiDAR: car1 at 2 m/s from levine_lap_right.yaml's start, car2 at 1.5 m/s 7.5 s of a
# lap ahead of it (fleet_levine_four.yaml's car2): car1 closes on car2 round the corners.
map: ../maps/levine.yaml
time_limit: 30
seed: 0
lidar: realistic
cars:
  - name: car1
    start: {x: 7.0, y: -0.175, yaw: 3.141592653589793}
    follower: {side: -1, velocity: 2.0, desired_distance: 1.0}
  - name: car2
    start: {x: -7.2, y: -0.15, yaw: 3.141592653589793}
    follower: {side: -1, velocity: 1.5, desired_distance: 1.0}
