// The JavaScript follower's unit tests: node --test test_follower.js
"use strict";

const test = require("node:test");
const assert = require("node:assert");
const { drive, MAX_STEERING } = require("./follower.js");

const params = { side: -1, velocity: 2.0, desired_distance: 1.0 };
const wall = (distance, angle = 0.0) => ({ distance, angle, along_min: -1.0, along_max: 3.0 });

test("at the desired distance and parallel it drives straight at the set speed", () => {
  const [speed, steering] = drive({ right_robust: wall(1.0) }, params);
  assert.strictEqual(speed, 2.0);
  assert.ok(Math.abs(steering) < 1e-9);
});

test("too far from the right wall it steers right, toward it; too close, left", () => {
  assert.ok(drive({ right_robust: wall(1.3) }, params)[1] < 0);
  assert.ok(drive({ right_robust: wall(0.7) }, params)[1] > 0);
});

test("a wall across the path turns it away from the followed wall; a cone does not", () => {
  const ahead = (length) => ({ free_ahead: 1.5, front: { along_min: -length / 2, along_max: length / 2 } });
  assert.strictEqual(drive({ right_robust: wall(1.0), ...ahead(4.0) }, params)[1], MAX_STEERING);
  assert.ok(Math.abs(drive({ right_robust: wall(1.0), ...ahead(0.1) }, params)[1]) < 1e-9);
});

test("the steering is held to the car's limit", () => {
  assert.strictEqual(drive({ right_robust: wall(5.0) }, params)[1], -MAX_STEERING);
});
