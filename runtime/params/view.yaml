# `racecar view`: where its Foxglove server and web page listen, and what they draw.
host: 127.0.0.1        # loopback: the views take no credentials, so reaching them from elsewhere is a choice (--host)
foxglove_port: 8765    # the Foxglove WebSocket server's customary port (Foxglove's docs, foxglove_bridge's default)
web_port: 8080         # the built-in web page (ours; the usual unprivileged HTTP port)
