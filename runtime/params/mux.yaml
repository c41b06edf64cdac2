# Priority mux, after the MIT racecar's ackermann_cmd_mux (racecar/config/*/mux.yaml).
priority: [teleop, safety, nav_0]  # highest first: the real car's ordering
timeout: 0.2                       # s of sim time an input stays valid after its last message (ackermann_cmd_mux `timeout: 0.2`)
heartbeat_period: 0.05             # s, ours: the mux re-publishes its output at least this often, so a silent mux is detectable
