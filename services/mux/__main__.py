"""`python -m services.mux`: the mux as a process."""
from runtime.bus import service_main
from services.mux.node import DESCRIPTION, add_arguments, configure, run

raise SystemExit(service_main("mux", DESCRIPTION, add_arguments, configure, run))
