# Keyboard teleop (racecar/operate/teleop.py), after teleop_twist_keyboard: a key press changes the command
# by a step; the limits are car.yaml's max_speed and max_steering_angle.
speed_step: 0.25        # m/s per press (teleop_twist_keyboard's speed step is 10 %; ours a quarter of the seed's 1 m/s)
steering_step: 0.05     # rad per press, about 1/7 of the 0.34 rad lock
deadman: 0.7            # s: commands go out only this long after the last key (longer than the 0.5-0.66 s initial
                        #   key-repeat delay of macOS and X11 terminals, so a held key keeps driving)
publish_rate: 20.0      # Hz while keys keep arriving (the MIT racecar's joy_teleop publishes at 20 Hz)
rtt_period: 1.0         # s between round-trip measurements to the mux (the stamps are advanced by it)
