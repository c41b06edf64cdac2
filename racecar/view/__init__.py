"""`racecar view`: watch a running car. One read-only process (the monitor role)
subscribes once (feed.py) and serves two views of it: a Foxglove WebSocket
server (foxglove_live.py, for the Foxglove app) and a built-in web page
(web.py, for a browser with nothing installed)."""
