"""A Ray to run on: an embedded one on this machine's cores (started here, shut down after, nothing
left running) or an existing cluster (`address`), for the sweeps and the experiments' rows."""
from __future__ import annotations

import os
from contextlib import contextmanager
from typing import Iterator


@contextmanager
def connected(address: str | None = None, node_ip: str | None = None) -> Iterator[None]:
    """Ray initialised for the block. `node_ip`: this machine's address on the cluster's network, where
    Ray's guess (the default route's) is not it. A Ray already initialised is used as it is."""
    import ray

    own = not ray.is_initialized()
    if own:
        if address is not None:
            ray.init(address=address, log_to_driver=False, _node_ip_address=node_ip)
        else:
            ray.init(num_cpus=os.cpu_count(), include_dashboard=False, log_to_driver=False)
    try:
        yield
    finally:
        if own:
            ray.shutdown()
