# UPenn Levine Hall (../maps/levine.yaml), realistic LiDAR: laps of the inner block on its wall,
# anticlockwise (left wall): four convex corners wrapped round, a 0.9 m recess and the doors passed by.
map: ../maps/levine.yaml
start: {x: -1.875, y: -0.175, yaw: 0.0}
follower: {side: 1, velocity: 2.0, desired_distance: 1.0}
time_limit: 60
seed: 0
lidar: realistic
