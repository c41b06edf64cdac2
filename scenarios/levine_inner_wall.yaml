# UPenn Levine Hall (a real SLAM map, ../maps/levine.yaml): along the south corridor on the inner
# block's wall, round the corner and up the east corridor. Every coordinate of the map is negative
# or near it: the map's origin is at (-51.2, -51.2).
map: ../maps/levine.yaml
start: {x: -1.875, y: -0.175, yaw: 0.0}
follower: {side: 1, velocity: 1.0, desired_distance: 1.0}
end: {x: 9.7, y: 5.0, radius: 1.0}
time_limit: 40
seed: 0
lidar: packaged   # the clean sensor of lidar.yaml (the default is the realistic one)
