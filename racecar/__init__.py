"""Shared runtime of the racecar stack: parameters, the Zenoh bus, key
expressions, process launching and the `racecar` command line."""
