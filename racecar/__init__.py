"""The tools above the services: the `racecar` command (up, scenario,
experiment), the process launcher, the remote monitor, the scenario runner
and its metrics, the seed report's experiments, and the in-process closed
loop. Nothing below this package imports it."""
