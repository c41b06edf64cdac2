# A pass of the U-course on the right (outer) wall at 2 m/s (Table 1's protocol at a higher speed).
map: builtin:u_course
start: {x: 1.5, y: 1.0, yaw: 0.0}
follower: {side: -1, velocity: 2.0, desired_distance: 1.0}
end: {x: 2.5, y: 5.0, radius: 1.0}
time_limit: 60
seed: 0
