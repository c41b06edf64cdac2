# A corridor with a gap (an alcove), two doorways and a narrowing to 1.6 m: the pursuit follower gets through.
map: builtin:corridor
start: {x: 1.5, y: 1.0, yaw: 0.0}
follower: {side: -1, velocity: 1.0, desired_distance: 1.0}
end: {x: 37.0, y: 1.25, radius: 1.0}
time_limit: 60
seed: 0
