# The stack on a real Zenoh router: `docker compose up`, authenticated: create the
# credentials first (`racecar credentials init ./credentials`; another directory:
# RACECAR_CREDENTIALS_DIR). Every service is built from the one Dockerfile and runs
# the same command as `python -m services.<name>`; it finds the router through
# RACECAR_CONNECT and signs in with its role's file. The router (zenohd) enforces the
# roles of runtime/access.py from credentials/zenohd.json5. Monitor or drive from
# another machine through this host's port 7447 with operator.json5 or monitor.json5.
x-service: &service
  build: .
  image: racecar-zenoh:0.1.0
  environment:
    RACECAR_CONNECT: tcp/router:7447
    RACECAR_NAMESPACE: ${RACECAR_NAMESPACE:-}
    RACECAR_CREDENTIALS: /credentials
  volumes:
    - ${RACECAR_CREDENTIALS_DIR:-./credentials}:/credentials:ro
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
    command: ["-c", "/credentials/zenohd.json5"]
    volumes:
      - ${RACECAR_CREDENTIALS_DIR:-./credentials}:/credentials:ro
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
