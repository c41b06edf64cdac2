"""`python -m services.sim`: the simulator as a process."""
from runtime.bus import service_main
from services.sim.node import DESCRIPTION, add_arguments, configure, run

raise SystemExit(service_main("sim", DESCRIPTION, add_arguments, configure, run))
