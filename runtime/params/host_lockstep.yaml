# host.yaml for a stack on the lockstep clock (racecar.evaluation.runner, `--lockstep`): the normal scheduler for
# every process. Real-time priority buys a wall-clock deadline, and lockstep has none: its sim waits for
# the loop however long it takes, so the answer is the same either way. Under SCHED_FIFO a lockstep run,
# which works flat out, would instead take the cores from anything of lower priority, a stack on the
# wall clock beside it included (its sim runs under the normal scheduler, host.yaml), and make that car late.
cpu_wake_latency_us: 0   # as host.yaml: cold caches after each wait only slow the run down
realtime_priority:       # merged over host.yaml's: each process named there, back to the normal scheduler
  router: null
  safety: null
  mux: null
  ros2_bridge: null
  perception: null
  wall_follower: null
  sim: null
