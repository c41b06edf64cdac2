"""`python -m services.wall_follower`: the wall follower as a process."""
from runtime.bus import service_main
from services.wall_follower.node import DESCRIPTION, add_arguments, configure, run

raise SystemExit(service_main("wall_follower", DESCRIPTION, add_arguments, configure, run))
