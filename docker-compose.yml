# The stack on a real Zenoh router, authenticated: `docker compose up`.
#   1. credentials first: `racecar credentials init ./credentials` (another directory: RACECAR_CREDENTIALS_DIR);
#   2. `docker compose up -d`; where no registry is reachable, add the offline file (docs/operating/docker.md):
#      `docker compose -f docker-compose.yml -f docker-compose.offline.yml up -d`.
# Every service is built from the one Dockerfile and runs the command `python -m services.<name>` runs
# anywhere; it finds the router through RACECAR_CONNECT and signs in with its own role's credential, a
# secret only it is given. The router (zenohd) enforces the roles of runtime/access.py. Drive or watch
# from another machine through this host's port 7447 with operator.json5 or monitor.json5; the live view
# (Foxglove ws://HOST:8765, web page http://HOST:8080/) is published on loopback unless
# RACECAR_VIEW_BIND says otherwise: it takes no credentials.
x-service: &service
  build: .
  image: racecar-zenoh:0.1.0
  environment: &environment
    RACECAR_CONNECT: tcp/router:7447
    RACECAR_NAMESPACE: ${RACECAR_NAMESPACE:-}
  depends_on: &on-router
    router:
      condition: service_started
  # A crashed service comes back; `docker compose stop` (and `docker kill`, which Docker counts as a stop
  # on purpose) leaves it stopped.
  restart: unless-stopped
  stop_signal: SIGTERM
  stop_grace_period: 10s
  # The real-time scheduling of runtime/params/host.yaml (SCHED_FIFO for the control loop); refused, a
  # service runs on under the normal scheduler and says so. Holding the CPUs' wake-up latency as well
  # takes the host's device: `devices: ["/dev/cpu_dma_latency"]` (docs/operating/real-car.md, "Real-time tuning").
  cap_add: [SYS_NICE]

# Healthy: its liveliness token and its own health reports are on the bus (racecar/stack/healthcheck.py).
# start_period covers numba compiling the sim's and perception's kernels on a first start.
x-healthcheck: &healthcheck
  interval: 5s
  timeout: 15s
  retries: 3
  start_period: 90s

services:
  router:
    # zenohd 1.10.2: the version of the eclipse-zenoh Python package the services link (pyproject.toml);
    # a 1.x router speaks the 1.x protocol, and the ACL schema of zenohd.json5 is the 1.10 one.
    image: eclipse/zenoh:1.10.2
    init: true
    # -l: the image's default tcp/[::]:7447 fails on hosts without IPv6. The REST plugin (GET
    # http://127.0.0.1:8000/@/local/router) is for debugging; it bypasses the roles, so it is published on
    # loopback only.
    command: ["-c", "/run/secrets/zenohd.json5", "-l", "tcp/0.0.0.0:7447", "--rest-http-port", "8000"]
    secrets: [zenohd.json5, users.txt]
    ports:
      - "${RACECAR_PORT:-7447}:7447"
      - "127.0.0.1:${RACECAR_REST_PORT:-8000}:8000"
    restart: unless-stopped

  sim:
    <<: *service
    command: ["python", "-m", "services.sim", "--map=builtin:loop"]  # sim.yaml's demo_map: a closed ring
    environment: {<<: *environment, RACECAR_CREDENTIALS: /run/secrets/sim.json5}
    secrets: [sim.json5]
    healthcheck: {<<: *healthcheck, test: ["CMD", "python", "-m", "racecar.stack.healthcheck", "sim"]}
    # The sim moves the car: it starts once the services that command and stop it are up.
    depends_on:
      <<: *on-router
      perception: {condition: service_healthy}
      wall_follower: {condition: service_healthy}
      safety: {condition: service_healthy}
      mux: {condition: service_healthy}

  perception:
    <<: *service
    command: ["python", "-m", "services.perception"]
    environment: {<<: *environment, RACECAR_CREDENTIALS: /run/secrets/perception.json5}
    secrets: [perception.json5]
    healthcheck: {<<: *healthcheck, test: ["CMD", "python", "-m", "racecar.stack.healthcheck", "perception"]}

  wall_follower:
    <<: *service
    command: ["python", "-m", "services.wall_follower"]
    environment: {<<: *environment, RACECAR_CREDENTIALS: /run/secrets/wall_follower.json5}
    secrets: [wall_follower.json5]
    healthcheck: {<<: *healthcheck, test: ["CMD", "python", "-m", "racecar.stack.healthcheck", "wall_follower"]}

  safety:
    <<: *service
    command: ["python", "-m", "services.safety"]
    environment: {<<: *environment, RACECAR_CREDENTIALS: /run/secrets/safety.json5}
    secrets: [safety.json5]
    healthcheck: {<<: *healthcheck, test: ["CMD", "python", "-m", "racecar.stack.healthcheck", "safety"]}

  mux:
    <<: *service
    command: ["python", "-m", "services.mux"]
    environment: {<<: *environment, RACECAR_CREDENTIALS: /run/secrets/mux.json5}
    secrets: [mux.json5]
    healthcheck: {<<: *healthcheck, test: ["CMD", "python", "-m", "racecar.stack.healthcheck", "mux"]}

  view:
    <<: *service
    # Read-only: the monitor role. Listens on all of the container's interfaces; the host publishes it.
    command: ["python", "-m", "racecar.cli", "view", "--view-host=0.0.0.0"]
    environment: {<<: *environment, RACECAR_CREDENTIALS: /run/secrets/monitor.json5, RACECAR_ROLE: monitor}
    secrets: [monitor.json5]
    ports:
      - "${RACECAR_VIEW_BIND:-127.0.0.1}:${RACECAR_FOXGLOVE_PORT:-8765}:8765"
      - "${RACECAR_VIEW_BIND:-127.0.0.1}:${RACECAR_WEB_PORT:-8080}:8080"

# Each role's credential reaches only its own container (mounted at /run/secrets/NAME).
secrets:
  zenohd.json5: {file: "${RACECAR_CREDENTIALS_DIR:-./credentials}/zenohd.json5"}
  users.txt: {file: "${RACECAR_CREDENTIALS_DIR:-./credentials}/users.txt"}
  sim.json5: {file: "${RACECAR_CREDENTIALS_DIR:-./credentials}/sim.json5"}
  perception.json5: {file: "${RACECAR_CREDENTIALS_DIR:-./credentials}/perception.json5"}
  wall_follower.json5: {file: "${RACECAR_CREDENTIALS_DIR:-./credentials}/wall_follower.json5"}
  safety.json5: {file: "${RACECAR_CREDENTIALS_DIR:-./credentials}/safety.json5"}
  mux.json5: {file: "${RACECAR_CREDENTIALS_DIR:-./credentials}/mux.json5"}
  monitor.json5: {file: "${RACECAR_CREDENTIALS_DIR:-./credentials}/monitor.json5"}
