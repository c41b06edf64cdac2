# A 1.8 m corridor closed at the far end (builtin dead_end), realistic LiDAR: past a 0.75 m alcove,
# a multi-point turn at the end, and back out to the mouth (the end zone).
map: builtin:dead_end
start: {x: 2.0, y: 0.9, yaw: 0.0}
follower: {side: -1, velocity: 1.0, desired_distance: 1.0}
end: {x: 0.6, y: 0.9, radius: 0.5}
time_limit: 60
seed: 0
lidar: realistic
