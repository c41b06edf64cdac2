# The lockstep clock (sim.yaml `clock: lockstep`; services/sim/lockstep.py): after each scan goes out,
# the sim steps on only once every message of the control loop has been consumed by every one of these
# services that subscribes to it (their accounts on lockstep/<service>), as PX4/AirSim lockstep waits
# for the autopilot and CARLA's synchronous mode for its client's tick, but for a whole pipeline.
services: [perception, wall_follower, safety, mux]   # the control loop (runtime/access.py SERVICES, less the sim)
answer_timeout: 10.0   # wall s the sim waits for the loop to answer one scan before it gives up, names who did not
                       #   answer, and exits non-zero (ours: a cold start's longest scan, perception's first
                       #   local-map arcs on a loaded 2-core machine, is well under a second)
start_timeout: 60.0    # wall s for every one of them to give its first account once the sim runs (launch.py's
                       #   ALIVE_TIMEOUT_S: numba's first compile of perception's kernels on a fresh install)
