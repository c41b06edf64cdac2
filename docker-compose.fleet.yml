# Two cars in one world, each its own stack under its name (docs/operating/docker.md, "Two cars in compose"): `docker compose -f
# docker-compose.fleet.yml up`, after `racecar credentials init ./credentials-fleet --fleet car1,car2`
# (another directory: RACECAR_FLEET_CREDENTIALS_DIR); offline, add docker-compose.offline.yml as for one car.
# The cars start as `racecar up --cars 2` puts them: car1 4 m ahead of car2 on the loop's right wall.
# Each car's containers get only that car's credentials (DIR/car1/...), which let them act under car1/
# only; the sim, the one world of both, signs in as the fleet's sim; the router (zenohd) enforces it all.
x-service: &service
  build: .
  image: racecar-zenoh:0.1.0
  depends_on: &on-router
    router:
      condition: service_started
  restart: unless-stopped
  stop_signal: SIGTERM
  stop_grace_period: 10s
  cap_add: [SYS_NICE]

x-healthcheck: &healthcheck
  interval: 5s
  timeout: 15s
  retries: 3
  start_period: 90s

services:
  router:
    image: eclipse/zenoh:1.10.2
    init: true
    command: ["-c", "/run/secrets/zenohd.json5", "-l", "tcp/0.0.0.0:7447", "--rest-http-port", "8000"]
    secrets: [zenohd.json5, users.txt, fleet.json]  # fleet.json: the cars, for the offline router
    ports:
      - "${RACECAR_PORT:-7447}:7447"
      - "127.0.0.1:${RACECAR_REST_PORT:-8000}:8000"
    restart: unless-stopped

  sim:
    <<: *service
    command: ["python", "-m", "services.sim", "--map=builtin:loop", "--fleet-car=car1:6.0,1.0,0.0", "--fleet-car=car2:2.0,1.0,0.0"]
    environment: {RACECAR_CONNECT: "tcp/router:7447", RACECAR_CREDENTIALS: /run/secrets/sim.json5}
    secrets: [sim.json5]
    healthcheck: {<<: *healthcheck, test: ["CMD", "python", "-m", "racecar.stack.healthcheck", "sim"]}
    depends_on:
      <<: *on-router
      car1_perception: {condition: service_healthy}
      car1_wall_follower: {condition: service_healthy}
      car1_safety: {condition: service_healthy}
      car1_mux: {condition: service_healthy}
      car2_perception: {condition: service_healthy}
      car2_wall_follower: {condition: service_healthy}
      car2_safety: {condition: service_healthy}
      car2_mux: {condition: service_healthy}

  car1_perception:
    <<: *service
    command: ["python", "-m", "services.perception"]
    environment: {RACECAR_CONNECT: "tcp/router:7447", RACECAR_NAMESPACE: car1,
                  RACECAR_CREDENTIALS: /run/secrets/car1_perception.json5}
    secrets: [car1_perception.json5]
    healthcheck: {<<: *healthcheck, test: ["CMD", "python", "-m", "racecar.stack.healthcheck", "perception"]}

  car1_wall_follower:
    <<: *service
    command: ["python", "-m", "services.wall_follower"]
    environment: {RACECAR_CONNECT: "tcp/router:7447", RACECAR_NAMESPACE: car1,
                  RACECAR_CREDENTIALS: /run/secrets/car1_wall_follower.json5}
    secrets: [car1_wall_follower.json5]
    healthcheck: {<<: *healthcheck, test: ["CMD", "python", "-m", "racecar.stack.healthcheck", "wall_follower"]}

  car1_safety:
    <<: *service
    command: ["python", "-m", "services.safety"]
    environment: {RACECAR_CONNECT: "tcp/router:7447", RACECAR_NAMESPACE: car1,
                  RACECAR_CREDENTIALS: /run/secrets/car1_safety.json5}
    secrets: [car1_safety.json5]
    healthcheck: {<<: *healthcheck, test: ["CMD", "python", "-m", "racecar.stack.healthcheck", "safety"]}

  car1_mux:
    <<: *service
    command: ["python", "-m", "services.mux"]
    environment: {RACECAR_CONNECT: "tcp/router:7447", RACECAR_NAMESPACE: car1,
                  RACECAR_CREDENTIALS: /run/secrets/car1_mux.json5}
    secrets: [car1_mux.json5]
    healthcheck: {<<: *healthcheck, test: ["CMD", "python", "-m", "racecar.stack.healthcheck", "mux"]}

  car2_perception:
    <<: *service
    command: ["python", "-m", "services.perception"]
    environment: {RACECAR_CONNECT: "tcp/router:7447", RACECAR_NAMESPACE: car2,
                  RACECAR_CREDENTIALS: /run/secrets/car2_perception.json5}
    secrets: [car2_perception.json5]
    healthcheck: {<<: *healthcheck, test: ["CMD", "python", "-m", "racecar.stack.healthcheck", "perception"]}

  car2_wall_follower:
    <<: *service
    command: ["python", "-m", "services.wall_follower"]
    environment: {RACECAR_CONNECT: "tcp/router:7447", RACECAR_NAMESPACE: car2,
                  RACECAR_CREDENTIALS: /run/secrets/car2_wall_follower.json5}
    secrets: [car2_wall_follower.json5]
    healthcheck: {<<: *healthcheck, test: ["CMD", "python", "-m", "racecar.stack.healthcheck", "wall_follower"]}

  car2_safety:
    <<: *service
    command: ["python", "-m", "services.safety"]
    environment: {RACECAR_CONNECT: "tcp/router:7447", RACECAR_NAMESPACE: car2,
                  RACECAR_CREDENTIALS: /run/secrets/car2_safety.json5}
    secrets: [car2_safety.json5]
    healthcheck: {<<: *healthcheck, test: ["CMD", "python", "-m", "racecar.stack.healthcheck", "safety"]}

  car2_mux:
    <<: *service
    command: ["python", "-m", "services.mux"]
    environment: {RACECAR_CONNECT: "tcp/router:7447", RACECAR_NAMESPACE: car2,
                  RACECAR_CREDENTIALS: /run/secrets/car2_mux.json5}
    secrets: [car2_mux.json5]
    healthcheck: {<<: *healthcheck, test: ["CMD", "python", "-m", "racecar.stack.healthcheck", "mux"]}

# Each credential reaches only its own container (mounted at /run/secrets/NAME).
secrets:
  zenohd.json5: {file: "${RACECAR_FLEET_CREDENTIALS_DIR:-./credentials-fleet}/zenohd.json5"}
  users.txt: {file: "${RACECAR_FLEET_CREDENTIALS_DIR:-./credentials-fleet}/users.txt"}
  fleet.json: {file: "${RACECAR_FLEET_CREDENTIALS_DIR:-./credentials-fleet}/fleet.json"}
  sim.json5: {file: "${RACECAR_FLEET_CREDENTIALS_DIR:-./credentials-fleet}/sim.json5"}
  car1_perception.json5: {file: "${RACECAR_FLEET_CREDENTIALS_DIR:-./credentials-fleet}/car1/perception.json5"}
  car1_wall_follower.json5: {file: "${RACECAR_FLEET_CREDENTIALS_DIR:-./credentials-fleet}/car1/wall_follower.json5"}
  car1_safety.json5: {file: "${RACECAR_FLEET_CREDENTIALS_DIR:-./credentials-fleet}/car1/safety.json5"}
  car1_mux.json5: {file: "${RACECAR_FLEET_CREDENTIALS_DIR:-./credentials-fleet}/car1/mux.json5"}
  car2_perception.json5: {file: "${RACECAR_FLEET_CREDENTIALS_DIR:-./credentials-fleet}/car2/perception.json5"}
  car2_wall_follower.json5: {file: "${RACECAR_FLEET_CREDENTIALS_DIR:-./credentials-fleet}/car2/wall_follower.json5"}
  car2_safety.json5: {file: "${RACECAR_FLEET_CREDENTIALS_DIR:-./credentials-fleet}/car2/safety.json5"}
  car2_mux.json5: {file: "${RACECAR_FLEET_CREDENTIALS_DIR:-./credentials-fleet}/car2/mux.json5"}
