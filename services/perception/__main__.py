"""`python -m services.perception`: perception as a process."""
from runtime.bus import service_main
from services.perception.node import DESCRIPTION, add_arguments, configure, run

raise SystemExit(service_main("perception", DESCRIPTION, add_arguments, configure, run))
