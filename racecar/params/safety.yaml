# Baseline emergency stop of the seed report, section 2.3.
threshold: 0.5                        # m, smallest T that did not crash at 1 m/s in the seed's Table 2
front_half_angle: 0.5235987755982988  # rad, 30 deg either side of the front, seed section 2.3
