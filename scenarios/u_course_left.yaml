# The mirror run: the upper corridor, following the outer wall on the left.
map: builtin:u_course
start: {x: 1.5, y: 5.0, yaw: 0.0}
follower: {side: 1, velocity: 1.0, desired_distance: 1.0}
end: {x: 2.5, y: 1.0, radius: 1.0}
time_limit: 60
seed: 0
