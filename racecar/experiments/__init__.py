"""The seed report's experiments, reproduced through the full stack:
`racecar experiment table1` (wall following) and `table2` (safety)."""
