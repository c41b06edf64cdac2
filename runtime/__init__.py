"""What every service links: the Zenoh bus (`bus`), the key expressions
(`keys`), the parameter files (`params`) and the scan and frame geometry the
services share (`scan_geometry`, `frames`). Imports only `schemas`."""
