# The compose test's swap: the wall_follower service run by another implementation of its contract
# (minimal_follower.py: the JSON wire alone, nothing of this project imported), on the same image's
# Python and eclipse-zenoh, with the same credential and health check.
services:
  wall_follower:
    command: ["python", "/contract/minimal_follower.py"]
    volumes:
      - ./tests/compose/minimal_follower.py:/contract/minimal_follower.py:ro
