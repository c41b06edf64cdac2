# The suite `racecar grade` runs (docs/experiments/grading.md): every case one lockstep run of the whole
# stack from a start pose to an end zone, scored on the sim's ground truth (racecar/grading/scoring.py).
# Poses and zones are in the map frame (rear axle), m and rad; speeds m/s; times sim seconds. The maps
# are the built-in courses (services/sim/courses.py). Small enough to grade in a few minutes on 2 cores.
#
# Time limits: the route's length at the case's speed, plus 6 s (the start, the corners' slower arcs)
# and, where a follower must turn round (the dead end), 15 s (racecar/experiments/buildings.py's margin).
# end_at_rest: a wall case ends once the car has been at rest 5 s (the buildings suite's "stuck": no
# progress for 5 s; it would score 0 whatever came next); a safety case 1 s after the car stops (the
# seed's Table 2 protocol, racecar/experiments/table2.py HOLD_S).
name: racecar grade
cases:
  # ---------------------------------------------------------------- wall following
  - name: straight_left_2mps
    part: wall
    about: a straight corridor (2.5 m wide) on its left wall
    map: builtin:corridor
    start: {x: 1.5, y: 1.5, yaw: 0.0}
    side: 1
    speed: 2.0
    desired_distance: 1.0
    end: {x: 17.0, y: 1.5, radius: 1.0}    # 15.5 m on, before the left wall's doorway at x = 20
    time_limit: 14                          # 15.5 m / 2 m/s + 6 s
    end_at_rest: 5.0
  - name: doorways_right_2mps
    part: wall
    about: past a gap with an alcove and a doorway into a room, on the right wall, 0.7 m from it
    map: builtin:corridor
    start: {x: 1.5, y: 1.0, yaw: 0.0}       # 0.3 m off the desired line: the approach counts too
    side: -1
    speed: 2.0
    desired_distance: 0.7
    end: {x: 22.0, y: 0.7, radius: 1.0}     # past the gap (x 8-9.5) and the doorway (x 14-15)
    time_limit: 17                          # 20.5 m / 2 m/s + 6 s
    end_at_rest: 5.0
  - name: corners_left_2mps
    part: wall
    about: the U-course on its outer wall, two 90-degree left turns
    map: builtin:u_course
    start: {x: 1.5, y: 1.0, yaw: 0.0}
    side: -1
    speed: 2.0
    desired_distance: 1.0
    end: {x: 2.5, y: 5.0, radius: 1.0}      # the course's own end zone, the return corridor's end
    time_limit: 19                          # about 25 m / 2 m/s + 6 s
    end_at_rest: 5.0
  - name: corners_right_3mps
    part: wall
    about: the U-course the other way round, two 90-degree right turns
    map: builtin:u_course
    start: {x: 1.5, y: 5.0, yaw: 0.0}
    side: 1
    speed: 3.0
    desired_distance: 1.0
    end: {x: 2.5, y: 1.0, radius: 1.0}      # the lower corridor's end, 1 m off the outer wall
    time_limit: 15                          # about 25 m / 3 m/s + 6 s
    end_at_rest: 5.0
  - name: convex_corner_left_1mps
    part: wall
    about: round the corner of a block (the wall ends; a 90-degree left turn round it)
    map: builtin:loop
    start: {x: 14.0, y: 1.5, yaw: 0.0}      # 1 m off the block's south face (y = 2.5)
    side: 1
    speed: 1.0
    desired_distance: 1.0
    end: {x: 22.5, y: 5.0, radius: 1.0}     # 1 m off its east face (x = 21.5), 2.5 m past the corner
    time_limit: 18                          # about 11.5 m / 1 m/s + 6 s
    end_at_rest: 5.0
  - name: dead_end_2mps
    part: wall
    about: into a 1.8 m dead end past an alcove, turn round at its end, back out to the mouth
    map: builtin:dead_end
    start: {x: 2.0, y: 0.9, yaw: 0.0}
    side: -1
    speed: 2.0
    desired_distance: 0.7
    end: {x: 0.6, y: 0.9, radius: 0.5}      # the course's own end zone, back at the mouth
    time_limit: 28                          # about 25 m / 2 m/s + 15 s for the turn
    end_at_rest: 5.0
  # ---------------------------------------------------------------- the safety controller
  # A cone in the lane of a car following a straight wall at 1 m; it is placed as the seed's Table 2
  # places it: the distance to reach the speed (v^2 / (2 x 3.5 m/s^2), car.yaml max_acceleration), 3 m
  # at speed, and 2.5 m more. The stack's own follower holds its line and speed here (its obstacle
  # braking off, as in Table 2), so the safety controller alone stops the car; a follower of your own
  # should do the same.
  - name: cone_1mps
    part: safety
    about: a cone ahead at 1 m/s
    map: builtin:straight_wall
    start: {x: 0.0, y: 1.0, yaw: 0.0}
    side: -1
    speed: 1.0
    desired_distance: 1.0
    obstacles: [{x: 5.64, y: 1.0, radius: 0.15}]   # 1^2 / 7 + 5.5
    time_limit: 11                          # reach the cone, brake, 1 s at rest, 4 s more (Table 2's)
    end_at_rest: 1.0
  - name: cone_2mps
    part: safety
    about: a cone ahead at 2 m/s
    map: builtin:straight_wall
    start: {x: 0.0, y: 1.0, yaw: 0.0}
    side: -1
    speed: 2.0
    desired_distance: 1.0
    obstacles: [{x: 6.07, y: 1.0, radius: 0.15}]   # 2^2 / 7 + 5.5
    time_limit: 9
    end_at_rest: 1.0
  - name: cone_3mps
    part: safety
    about: a cone ahead at 3 m/s
    map: builtin:straight_wall
    start: {x: 0.0, y: 1.0, yaw: 0.0}
    side: -1
    speed: 3.0
    desired_distance: 1.0
    obstacles: [{x: 6.79, y: 1.0, radius: 0.15}]   # 3^2 / 7 + 5.5
    time_limit: 9
    end_at_rest: 1.0
