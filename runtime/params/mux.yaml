# Priority mux, after the MIT racecar's ackermann_cmd_mux (racecar/config/*/low_level_mux.yaml and
# high_level_mux.yaml): each input by name, key, timeout and priority. The names are the `source`
# values of schemas.DriveCommand; the mux's own output key is drive/out (runtime/keys.py).
inputs:
  - name: teleop
    key: drive/teleop       # the operator's joystick or keyboard
    priority: 100           # higher wins: the real car's ordering teleop > safety > nav
    timeout: 0.2            # s of sim time valid after its last message (ackermann_cmd_mux `timeout: 0.2`)
  - name: safety
    key: drive/safety       # the safety controller's stop
    priority: 50
    timeout: 0.2            # ackermann_cmd_mux `timeout: 0.2`
  - name: nav_0
    key: drive/nav_0        # navigation: the wall follower
    priority: 10
    timeout: 0.2            # ackermann_cmd_mux `timeout: 0.2`
# Locks, as twist_mux's (twist_mux_locks.yaml): while a lock is engaged, every input of lower
# priority is masked. Ours engage on silence, so a dead or frozen process locks navigation out
# (its liveliness token alone proves nothing: a frozen process keeps it).
locks:
  - name: safety_alive
    key: safety/status      # the safety controller publishes it with every scan (40 Hz) and every stale tick
    priority: 50            # masks nav_0 (10): navigation drives only while the safety controller runs
    timeout: 0.1            # s of sim time: 4 scans missed
crawl_speed: 0.5            # m/s, ours: while a lock is engaged, teleop may still move the car at a walking pace
heartbeat_period: 0.05      # s, ours: the mux re-publishes its output at least this often, so a silent mux is detectable
