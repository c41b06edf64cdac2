# `racecar view`: where its Foxglove server and web page listen, and what they draw.
host: 127.0.0.1        # loopback: the views take no credentials, so reaching them from elsewhere is a choice (--view-host)
foxglove_port: 8765    # the Foxglove WebSocket server's customary port (Foxglove's docs, foxglove_bridge's default)
web_port: 8080         # the built-in web page (ours; the usual unprivileged HTTP port)
# The web page (racecar/view/web.py): what each browser is sent, and how often. Ours, sized for a phone on Wi-Fi.
web_rate_hz: 20.0      # pose and scan sends per second per browser: half the LiDAR's 40 Hz, smooth on a screen, half the bytes
web_status_hz: 4.0     # status panel refreshes per second: racecar monitor's REFRESH_HZ
web_scan_beams: 360    # most beams of a scan sent: 1081 become every 4th (1 deg apart over 270 deg), about 2 KB of JSON
web_trail_poses: 600   # poses the page keeps for the car's trail: 30 s at web_rate_hz
