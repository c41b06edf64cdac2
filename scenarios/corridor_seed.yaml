# The corridor with the seed's PD controller and threshold stop: it does not get through the narrowing.
map: builtin:corridor
start: {x: 1.5, y: 1.0, yaw: 0.0}
follower: {controller: seed, side: -1, velocity: 1.0, desired_distance: 1.0}
safety: {controller: seed}
end: {x: 37.0, y: 1.25, radius: 1.0}
time_limit: 60
seed: 0
