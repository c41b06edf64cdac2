# Safety controller. `controller: seed` is the seed report's fixed threshold (section 2.3);
# `controller: predictive` is ours (services/safety/predictive.py).
controller: predictive
# The seed's rule:
threshold: 0.5                        # m, smallest T that did not crash at 1 m/s in the seed's Table 2
front_half_angle: 0.5235987755982988  # rad, 30 deg either side of the front, seed section 2.3
# The predictive rule (ours); the delay and the braking limit come from car.yaml:
margin: 0.25             # m, gap left between the front bumper and the obstacle (target 0.3 +- 0.1)
latency: 0.01            # s, scan to stop command reaching the car, on top of car.yaml's command_delay
sweep_step: 0.02         # m, step of the swept footprint along the arc
release_margin: 0.15     # m, extra clear path needed to release a stop (hysteresis)
min_hold: 0.5            # s, shortest stop
stale_timeout: 0.2       # s of sim time without a scan before the car is stopped (fail-safe)
max_check_distance: 8.0  # m, longest swept path checked
