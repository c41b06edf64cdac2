# Four cars on laps of UPenn Levine Hall's inner block (../maps/levine.yaml), clockwise on the right
# wall, realistic LiDAR, at 1.5 and 2 m/s in turn: each faster car closes on the slower one ahead
# (car1 on car4, 5 m ahead of it at the start; car3 on car2 is a lap's business). The starts are
# points of one car's lap (levine_lap_right.yaml) 2.5 to 12.5 s apart.
map: ../maps/levine.yaml
time_limit: 30
seed: 0
lidar: realistic
cars:
  - name: car1
    start: {x: 7.0, y: -0.175, yaw: 3.141592653589793}    # levine_lap_right.yaml's start
    follower: {side: -1, velocity: 2.0, desired_distance: 1.0}
  - name: car2
    start: {x: -7.2, y: -0.15, yaw: 3.141592653589793}    # 7.5 s along the lap
    follower: {side: -1, velocity: 1.5, desired_distance: 1.0}
  - name: car3
    start: {x: -8.6, y: 8.65, yaw: 0.0}                   # 17.5 s along
    follower: {side: -1, velocity: 2.0, desired_distance: 1.0}
  - name: car4
    start: {x: 9.72, y: 1.88, yaw: -1.5707963267948966}   # 30 s along
    follower: {side: -1, velocity: 1.5, desired_distance: 1.0}
