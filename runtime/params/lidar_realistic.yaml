# The Hokuyo UST-10LX as it behaves, not as ray casting does (`--lidar-params realistic`):
# only the values that differ from lidar.yaml.
noise_std: 0.02                # m, 1 sigma: the UST-10LX datasheet's accuracy is +-40 mm, taken as 2 sigma
dropout: 0.01                  # 1 % of beams lost anywhere (dark or absorbing patches; Kneip et al., ICRA 2009,
                               #   measured lost and faulty returns on black and foam targets of the URG-04LX)
grazing_start: 1.2217304763960306  # rad, 70 deg: past it shiny surfaces stop returning (Kneip et al. 2009)
grazing_dropout: 0.8           # at 90 deg 4 returns in 5 are lost (ours, after Kneip et al.'s incidence tests)
edge_jump: 0.3                 # m, a depth edge (a door frame, a cone in front of a wall)
mixed_pixel_probability: 0.5   # half the edge beams blend the two ranges: mixed pixels are the UST-20LX's main
                               #   error (Cooper et al., Photonics 5(2) 12, 2018)
latency: 0.025                 # s: urg_node stamps a scan at its first beam, the last arrives one sweep (25 ms) later
sweep: true                    # the UST-10LX's head turns once a scan: beam i is taken i x 1/1440 of 25 ms after the
                               #   first, so a moving, turning car's scan is distorted as the real one's
