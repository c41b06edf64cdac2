# The seed's safety test: a cone straight ahead, the car following the wall at 1 m/s.
map: builtin:straight_wall
start: {x: 0.0, y: 1.0, yaw: 0.0}
follower: {side: -1, velocity: 1.0, desired_distance: 1.0}
safety: {seed: {threshold: 0.5}}
obstacles: [{x: 10.0, y: 1.0, radius: 0.15}]
time_limit: 20
seed: 0
