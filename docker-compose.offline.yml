# Where no image registry is reachable (eclipse/zenoh cannot be pulled), the router is the project's own
# (`python -m racecar.stack.router`, a Zenoh session in router mode, same roles) from the stack's image:
#   docker compose -f docker-compose.yml -f docker-compose.offline.yml up -d
# Build the image on a local base first (docs/operating/docker.md). No REST plugin (plugins are zenohd's): its
# loopback port stays unanswered.
services:
  router:
    image: racecar-zenoh:0.1.0
    build: .
    init: false
    command: ["python", "-m", "racecar.stack.router", "--listen=tcp/0.0.0.0:7447", "--credentials=/run/secrets"]
    environment:
      RACECAR_NAMESPACE: ${RACECAR_NAMESPACE:-}
    stop_signal: SIGTERM
    healthcheck:
      test: ["CMD", "python", "-m", "racecar.stack.healthcheck", "router", "--listen=tcp/0.0.0.0:7447"]
      interval: 5s
      timeout: 10s
      retries: 3
