"""One logging set-up for every process of the stack."""
from __future__ import annotations

import logging
import os


def setup_logging(level: str = "INFO") -> None:
    """Log to stderr at `level` (RACECAR_LOG_LEVEL wins). The first call in a process decides: the
    `racecar` command makes it, at WARNING unless --verbose, so a tool's INFO chatter stays out of the
    way; a service's log is its file, at INFO."""
    logging.basicConfig(
        level=os.environ.get("RACECAR_LOG_LEVEL", level).upper(),
        format="%(asctime)s %(name)s %(levelname)s %(message)s",
    )
