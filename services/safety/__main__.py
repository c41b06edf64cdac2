"""`python -m services.safety`: the safety controller as a process."""
from runtime.bus import service_main
from services.safety.node import DESCRIPTION, add_arguments, configure, run

raise SystemExit(service_main("safety", DESCRIPTION, add_arguments, configure, run))
