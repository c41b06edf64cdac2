# The stack on a real Zenoh router: `docker compose up`.
# Every service is built from the one Dockerfile and runs the same command as
# `python -m services.<name>`; it finds the router through RACECAR_CONNECT.
# Monitor from another machine by connecting to this host's port 7447.
x-service: &service
  build: .
  image: racecar-zenoh:0.1.0
  environment:
    RACECAR_CONNECT: tcp/router:7447
    RACECAR_NAMESPACE: ${RACECAR_NAMESPACE:-}
  depends_on:
    - router
  restart: unless-stopped
  stop_signal: SIGTERM
  stop_grace_period: 10s

services:
  router:
    # zenohd, matching the eclipse-zenoh 1.10 Python package the services use.
    image: eclipse/zenoh:1.10.2
    init: true
    ports:
      - "7447:7447"
    restart: unless-stopped

  sim:
    <<: *service
    command: ["python", "-m", "services.sim", "--map=builtin:loop"]  # sim.yaml's demo_map: a closed ring

  perception:
    <<: *service
    command: ["python", "-m", "services.perception"]

  wall_follower:
    <<: *service
    command: ["python", "-m", "services.wall_follower"]

  safety:
    <<: *service
    command: ["python", "-m", "services.safety"]

  mux:
    <<: *service
    command: ["python", "-m", "services.mux"]
