// racecar view's web page: JSON over /ws (racecar/view/web.py) drawn on a canvas in map metres.
// Messages: hello (car geometry, trail length), map (an OccupancyMap: its PNG drawn as it is),
// obstacles, pose (the rear axle in the map frame), scan (laser frame), status (the dashboard).
"use strict";

const RECONNECT_FIRST_MS = 500; // the first retry: a restarted view is back within about this
const RECONNECT_MAX_MS = 8000; // the backoff's ceiling: a view down for long is still found within 8 s
const STATUS_STALE_MS = 2000; // status older than this (several of its 4 Hz refreshes) is greyed out
const FIT_MARGIN = 0.95; // the fitted map fills 95 % of the canvas, so its walls are not on the edge
const ZOOM_STEP = 1.15; // per wheel notch
const TRAIL_MIN_STEP_M = 0.01; // a car at rest adds no trail points
const TRAIL_JUMP_M = 1.0; // farther than a car moves between two poses: a reset, so the trail starts again
const NODE_SILENT_S = 2.0; // racecar monitor's STALE_S: a node whose health is older is shown silent
const HEADING_MIN_M = 0.5; // the heading arrow reaches at least this far from the rear axle: visible past the nose
const COLOURS = {
  background: "#1d2126",
  trail: "rgba(66, 165, 245, 0.8)",
  scan: "#ff5252",
  car: "#ffca28",
  carCollided: "#ef5350",
  heading: "#212121",
  obstacle: "#ab47bc",
  lidar: "#212121",
};

const canvas = document.getElementById("map");
const ctx = canvas.getContext("2d");
const followBox = document.getElementById("follow");
const connection = document.getElementById("connection");
const statusPanel = document.getElementById("status");

const state = {
  car: null, // from hello
  trailMax: 600,
  map: null, // the map message
  mapImage: null, // its PNG, decoded
  obstacles: [],
  pose: null,
  scan: null,
  trail: [],
  view: { cx: 0, cy: 0, scale: 20 }, // map point at the canvas centre, pixels per metre
  fitted: false,
  statusAt: 0,
  dirty: true,
};

// ---------------------------------------------------------------------------------- the connection

let socket = null;
let retryMs = RECONNECT_FIRST_MS;
let everConnected = false;

function setConnection(connected, text) {
  connection.dataset.state = connected ? "connected" : "disconnected";
  connection.textContent = text;
}

function connect() {
  const url = new URL("ws", window.location.href);
  url.protocol = url.protocol === "https:" ? "wss:" : "ws:";
  setConnection(false, everConnected ? "disconnected, reconnecting…" : "connecting…");
  socket = new WebSocket(url);
  socket.onopen = () => {
    retryMs = RECONNECT_FIRST_MS;
    everConnected = true;
    setConnection(true, "connected");
  };
  socket.onmessage = (event) => {
    let message;
    try {
      message = JSON.parse(event.data);
    } catch (error) {
      console.warn("racecar view: not JSON", error);
      return;
    }
    const handler = HANDLERS[message.type];
    if (handler) handler(message);
  };
  socket.onclose = () => {
    socket = null;
    statusPanel.classList.add("stale");
    setConnection(false, `disconnected, retrying in ${(retryMs / 1000).toFixed(1)} s`);
    window.setTimeout(connect, retryMs);
    retryMs = Math.min(retryMs * 2, RECONNECT_MAX_MS);
  };
}

// ---------------------------------------------------------------------------------- the messages

const HANDLERS = {
  hello(m) {
    state.car = m.car;
    state.trailMax = m.trail_poses;
    state.dirty = true;
  },
  map(m) {
    const image = new Image();
    image.onload = () => {
      const changed = !state.map || state.map.name !== m.name;
      state.map = m;
      state.mapImage = image;
      document.getElementById("map-name").textContent = `map ${m.name} (${m.width}×${m.height} cells, ` +
        `${m.resolution} m)`;
      if (changed) {
        state.trail = [];
        fitMap();
      }
      state.dirty = true;
    };
    image.src = `data:image/png;base64,${m.png}`;
  },
  obstacles(m) {
    state.obstacles = m.obstacles;
    state.dirty = true;
  },
  pose(m) {
    const previous = state.pose;
    if (previous && (m.stamp < previous.stamp || Math.hypot(m.x - previous.x, m.y - previous.y) > TRAIL_JUMP_M)) {
      state.trail = []; // the sim restarted or the car was reset
    }
    const tip = state.trail[state.trail.length - 1];
    if (!tip || Math.hypot(m.x - tip.x, m.y - tip.y) >= TRAIL_MIN_STEP_M) {
      state.trail.push({ x: m.x, y: m.y });
      if (state.trail.length > state.trailMax) state.trail.splice(0, state.trail.length - state.trailMax);
    }
    state.pose = m;
    state.dirty = true;
  },
  scan(m) {
    state.scan = m;
    state.dirty = true;
  },
  status(m) {
    showStatus(m);
  },
};

// ---------------------------------------------------------------------------------- the status panel

function fmt(value, unit = "", digits = 2) {
  if (value === null || value === undefined) return "--";
  if (typeof value === "number") return `${value.toFixed(digits)}${unit}`;
  return `${value}${unit}`;
}

function show(id, value, unit = "", digits = 2, level = "") {
  const element = document.getElementById(id);
  element.textContent = fmt(value, unit, digits);
  element.dataset.value = value === null || value === undefined ? "" : String(value);
  element.className = level;
}

function rows(tbody, cells) {
  tbody.replaceChildren(...cells.map(([key, values]) => {
    const row = document.createElement("tr");
    row.dataset.key = key;
    for (const [text, level] of values) {
      const cell = document.createElement("td");
      cell.textContent = text;
      if (level) cell.className = level;
      row.append(cell);
    }
    return row;
  }));
}

function showStatus(s) {
  state.statusAt = performance.now();
  statusPanel.classList.remove("stale");
  show("sim-time", s.sim_time, " s");
  show("rtf", s.realtime_factor);
  show("speed", s.speed, " m/s");
  show("steering", s.steering_angle, " rad");
  show("wall-distance", s.wall_distance, " m");
  show("wall-error", s.wall_error, " m");
  show("follower-mode", s.follower_mode);
  show("speed-limit", s.speed_limit);
  show("late-commands", s.late_commands, "", 0);
  show("collided", s.collided === null ? null : s.collided ? "COLLIDED" : "no", "", 0, s.collided ? "bad" : "");
  show("mux-input", s.mux_active === null ? "STOP (no valid input)" : s.mux_active, "", 0,
    s.mux_active === null ? "bad" : "");
  show("mux-lock", s.mux_locked.length ? s.mux_lock_reason || s.mux_locked.join(", ") : "none", "", 0,
    s.mux_locked.length ? "warn" : "");
  rows(document.querySelector("#mux-ages tbody"),
    Object.entries(s.mux_input_age).map(([name, age]) => [name, [[name], [fmt(age, " s")]]]));
  const engaged = s.safety_engaged;
  show("safety-state", engaged === null ? null : engaged ? "STOP" : "clear", "", 0, engaged ? "bad" : "ok");
  show("safety-reason", s.safety_reason);
  show("ittc", s.ittc, " s");
  rows(document.querySelector("#nodes tbody"), Object.entries(s.nodes).map(([name, n]) => {
    const silent = n.health_age_s === null || n.health_age_s > NODE_SILENT_S;
    const counters = Object.entries(n.counters).map(([k, v]) => `${k} ${v}`).join("\n");
    return [name, [[name], [n.alive ? "yes" : "NO", n.alive ? "ok" : "bad"],
      [fmt(n.health_age_s, " s") + (silent ? " SILENT" : ""), silent ? "warn" : ""],
      [counters, counters ? "counters warn" : "counters"]]];
  }));
  const web = s.web || {};
  const ignored = web["ws.ignored"] || 0;
  document.getElementById("web-stats").textContent = `${web.clients ?? "?"} browser(s) watching` +
    (ignored ? `, ${ignored} frame(s) from browsers ignored` : "");
}

window.setInterval(() => {
  if (performance.now() - state.statusAt > STATUS_STALE_MS) statusPanel.classList.add("stale");
}, STATUS_STALE_MS / 2);

// ---------------------------------------------------------------------------------- the view

function mapCorners(m) {
  const w = m.width * m.resolution, h = m.height * m.resolution;
  const c = Math.cos(m.origin.yaw), s = Math.sin(m.origin.yaw);
  return [[0, 0], [w, 0], [w, h], [0, h]].map(([x, y]) => [m.origin.x + c * x - s * y, m.origin.y + s * x + c * y]);
}

function fitMap() {
  if (!state.map) return;
  const corners = mapCorners(state.map);
  const xs = corners.map((p) => p[0]), ys = corners.map((p) => p[1]);
  const [x0, x1, y0, y1] = [Math.min(...xs), Math.max(...xs), Math.min(...ys), Math.max(...ys)];
  const width = canvas.clientWidth || 1, height = canvas.clientHeight || 1;
  state.view = {
    cx: (x0 + x1) / 2, cy: (y0 + y1) / 2,
    scale: FIT_MARGIN * Math.min(width / (x1 - x0), height / (y1 - y0)),
  };
  state.fitted = true;
  state.dirty = true;
}

function screenToMap(px, py) {
  const v = state.view;
  return [v.cx + (px - canvas.clientWidth / 2) / v.scale, v.cy - (py - canvas.clientHeight / 2) / v.scale];
}

function resize() {
  const ratio = window.devicePixelRatio || 1;
  canvas.width = Math.max(1, Math.round(canvas.clientWidth * ratio));
  canvas.height = Math.max(1, Math.round(canvas.clientHeight * ratio));
  if (!state.fitted) fitMap();
  state.dirty = true;
}

function draw() {
  const ratio = window.devicePixelRatio || 1;
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  ctx.fillStyle = COLOURS.background;
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  if (followBox.checked && state.pose) {
    state.view.cx = state.pose.x;
    state.view.cy = state.pose.y;
  }
  const v = state.view;
  const k = ratio * v.scale;
  // Map metres to canvas pixels, y up as in the map frame.
  ctx.setTransform(k, 0, 0, -k, ratio * canvas.clientWidth / 2 - k * v.cx, ratio * canvas.clientHeight / 2 + k * v.cy);
  const pixel = 1 / v.scale; // one CSS pixel, in metres
  drawMap();
  drawObstacles();
  drawTrail(pixel);
  drawScan(pixel);
  drawCar(pixel);
}

function drawMap() {
  const m = state.map;
  if (!m || !state.mapImage) return;
  ctx.save();
  ctx.translate(m.origin.x, m.origin.y);
  ctx.rotate(m.origin.yaw);
  // The PNG's top row is the map's highest: flip it back, one cell per resolution metres.
  ctx.translate(0, m.height * m.resolution);
  ctx.scale(m.resolution, -m.resolution);
  ctx.imageSmoothingEnabled = false; // cells stay crisp squares when zoomed in
  ctx.drawImage(state.mapImage, 0, 0);
  ctx.restore();
  canvas.dataset.map = m.name;
}

function drawObstacles() {
  ctx.fillStyle = COLOURS.obstacle;
  for (const o of state.obstacles) {
    ctx.beginPath();
    ctx.arc(o.x, o.y, o.radius, 0, 2 * Math.PI);
    ctx.fill();
  }
}

function drawTrail(pixel) {
  const trail = state.trail;
  canvas.dataset.trail = String(trail.length);
  if (trail.length < 2) return;
  ctx.strokeStyle = COLOURS.trail;
  ctx.lineWidth = 2 * pixel;
  ctx.beginPath();
  ctx.moveTo(trail[0].x, trail[0].y);
  for (const p of trail.slice(1)) ctx.lineTo(p.x, p.y);
  ctx.stroke();
}

function laserPose() {
  const p = state.pose;
  const lidarX = state.car ? state.car.lidar_x : 0;
  return { x: p.x + lidarX * Math.cos(p.yaw), y: p.y + lidarX * Math.sin(p.yaw), yaw: p.yaw };
}

function drawScan(pixel) {
  const scan = state.scan;
  if (!scan || !state.pose) {
    canvas.dataset.scanPoints = "0";
    return;
  }
  const laser = laserPose();
  const size = 3 * pixel;
  let points = 0;
  ctx.fillStyle = COLOURS.scan;
  scan.ranges.forEach((r, i) => {
    if (r === null) return;
    const angle = laser.yaw + scan.angle_min + i * scan.angle_increment;
    ctx.fillRect(laser.x + r * Math.cos(angle) - size / 2, laser.y + r * Math.sin(angle) - size / 2, size, size);
    points += 1;
  });
  canvas.dataset.scanPoints = String(points);
}

function drawCar(pixel) {
  const p = state.pose;
  const car = state.car; // hello comes first on every connection
  if (!p || !car) return;
  ctx.save();
  ctx.translate(p.x, p.y);
  ctx.rotate(p.yaw);
  ctx.fillStyle = p.collided ? COLOURS.carCollided : COLOURS.car;
  ctx.fillRect(-car.rear_axle_to_back, -car.width / 2, car.length, car.width);
  // The heading: an arrow from the rear axle through the nose.
  const nose = car.length - car.rear_axle_to_back;
  ctx.strokeStyle = COLOURS.heading;
  ctx.lineWidth = 2 * pixel;
  ctx.beginPath();
  ctx.moveTo(0, 0);
  ctx.lineTo(Math.max(nose, HEADING_MIN_M), 0);
  ctx.lineTo(nose - car.width / 3, car.width / 3);
  ctx.moveTo(Math.max(nose, HEADING_MIN_M), 0);
  ctx.lineTo(nose - car.width / 3, -car.width / 3);
  ctx.stroke();
  ctx.fillStyle = COLOURS.lidar;
  ctx.beginPath();
  ctx.arc(car.lidar_x, 0, Math.max(car.width / 8, 3 * pixel), 0, 2 * Math.PI);
  ctx.fill();
  ctx.restore();
  canvas.dataset.carX = p.x.toFixed(3);
  canvas.dataset.carY = p.y.toFixed(3);
  canvas.dataset.carYaw = p.yaw.toFixed(3);
}

function frame() {
  if (state.dirty) {
    state.dirty = false;
    draw();
  }
  window.requestAnimationFrame(frame);
}

// ---------------------------------------------------------------------------------- zoom, pan, follow

canvas.addEventListener("wheel", (event) => {
  event.preventDefault();
  const rect = canvas.getBoundingClientRect();
  const [mx, my] = screenToMap(event.clientX - rect.left, event.clientY - rect.top);
  const factor = event.deltaY < 0 ? ZOOM_STEP : 1 / ZOOM_STEP;
  const v = state.view;
  // Keep the map point under the cursor where it is.
  v.cx = mx - (mx - v.cx) / factor;
  v.cy = my - (my - v.cy) / factor;
  v.scale *= factor;
  state.dirty = true;
}, { passive: false });

let drag = null;
canvas.addEventListener("pointerdown", (event) => {
  drag = { x: event.clientX, y: event.clientY };
  canvas.setPointerCapture(event.pointerId);
  canvas.classList.add("dragging");
});
canvas.addEventListener("pointermove", (event) => {
  if (!drag) return;
  state.view.cx -= (event.clientX - drag.x) / state.view.scale;
  state.view.cy += (event.clientY - drag.y) / state.view.scale;
  drag = { x: event.clientX, y: event.clientY };
  followBox.checked = false; // panning away from the car ends following it
  state.dirty = true;
});
const endDrag = () => {
  drag = null;
  canvas.classList.remove("dragging");
};
canvas.addEventListener("pointerup", endDrag);
canvas.addEventListener("pointercancel", endDrag);

document.getElementById("fit").addEventListener("click", () => {
  followBox.checked = false;
  fitMap();
});
document.getElementById("clear-trail").addEventListener("click", () => {
  state.trail = [];
  state.dirty = true;
});
followBox.addEventListener("change", () => {
  state.dirty = true;
});
document.addEventListener("keydown", (event) => {
  if (event.key === "f") fitMap();
});

new ResizeObserver(resize).observe(canvas);
resize();
connect();
window.requestAnimationFrame(frame);
