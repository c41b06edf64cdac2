# Hokuyo UST-10LX, the MIT racecar's LiDAR (Hokuyo datasheet unless noted).
beams: 1081                    # 0.25 deg steps over 270 deg
field_of_view: 4.71238898038469  # rad, 270 deg
rate_hz: 40.0                  # scan rate
range_min: 0.02                # m
range_max: 10.0                # m, rated range (racecar_simulator `scan_max_range` is also 10)
noise_std: 0.01                # m, Gaussian range noise, racecar_simulator `scan_std_dev`
range_resolution: 0.001        # m, the sensor reports millimetres
