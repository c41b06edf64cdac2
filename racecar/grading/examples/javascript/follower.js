// A wall follower in JavaScript (Node.js 18 or later, no packages): the template's law, follower.py's
// drive(), in another language. It knows nothing of Zenoh: it reads one JSON line per wall estimate on
// its stdin and writes one JSON line back, and bridge.py puts it on the bus:
//
//   python bridge.py node follower.js                            # on a running stack without its follower
//   racecar grade --follower-cmd "python bridge.py node follower.js"
//   node --test test_follower.js                                 # the law's unit test
//
// Each line in:  {"estimate": <a perception/wall message, WallEstimate>, "params": {"side": -1,
//                 "velocity": 1.0, "desired_distance": 1.0}}
// Each line out: {"speed": <m/s>, "steering_angle": <rad, left positive>}
"use strict";

const readline = require("node:readline");

const KP = 1.0; // the seed's gain on the distance error
const KD = 0.5; // the seed's gain on the wall's slope; here on its direction (slope = tan(angle))
const MAX_STEERING = 0.34; // rad, the car's (car.yaml max_steering_angle)
const TURN_RADIUS = 0.92; // m, the car's tightest turn: 0.325 / tan(0.34)
const REACTION_S = 0.1; // s between seeing a wall ahead and the wheels answering
const MIN_WALL_LENGTH = 0.6; // m, a shorter thing ahead (a cone) is no corner

function drive(estimate, params) {
  const { side, velocity: speed, desired_distance: desired } = params;
  const wall = side > 0 ? estimate.left_robust : estimate.right_robust;
  const free = estimate.free_ahead;
  const front = estimate.front;
  if (free != null && free < desired + TURN_RADIUS + speed * REACTION_S
      && front != null && front.along_max - front.along_min >= MIN_WALL_LENGTH) {
    return [speed, -side * MAX_STEERING]; // a wall across the path: turn away from the followed one
  }
  if (wall == null) {
    return [speed, 0.0]; // nothing to follow: hold the wheel straight
  }
  const error = desired - wall.distance; // > 0: too close
  const steering = -side * KP * error + KD * wall.angle; // + - * only: the same doubles as follower.py
  return [speed, Math.max(-MAX_STEERING, Math.min(MAX_STEERING, steering))];
}

module.exports = { drive, MAX_STEERING };

if (require.main === module) {
  const lines = readline.createInterface({ input: process.stdin });
  lines.on("line", (line) => {
    const { estimate, params } = JSON.parse(line);
    const [speed, steering] = drive(estimate, params);
    process.stdout.write(JSON.stringify({ speed, steering_angle: steering }) + "\n");
  });
}
