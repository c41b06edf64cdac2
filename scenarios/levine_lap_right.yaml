# UPenn Levine Hall (../maps/levine.yaml), realistic LiDAR: laps of the inner block clockwise
# (right wall).
map: ../maps/levine.yaml
start: {x: 7.0, y: -0.175, yaw: 3.141592653589793}
follower: {side: -1, velocity: 2.0, desired_distance: 1.0}
time_limit: 60
seed: 0
lidar: realistic
