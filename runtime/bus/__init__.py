"""The one place that talks to Zenoh, for every service and tool: `Node` (typed pub/sub, queryables,
liveliness, health, the lockstep clock's accounts), how a process reaches the bus (`BusConfig`), clean
shutdown and the services' shared entry point. How a node handles messages: docs/concepts/nodes.md."""
from runtime.bus.config import DEFAULT_ENDPOINT, BusConfig, add_bus_arguments, add_host_arguments
from runtime.bus.counters import Counters
from runtime.bus.logs import setup_logging
from runtime.bus.main import service_main
from runtime.bus.node import CONTROL_PRIORITY, HEALTH_PERIOD_S, HOST, WARN_EVERY_S, Node
from runtime.bus.publisher import TypedPublisher
from runtime.bus.shutdown import ServiceFailed, Shutdown
from runtime.session import zenoh_config

__all__ = ["CONTROL_PRIORITY", "DEFAULT_ENDPOINT", "HEALTH_PERIOD_S", "HOST", "WARN_EVERY_S", "BusConfig", "Counters",
           "Node", "ServiceFailed", "Shutdown", "TypedPublisher", "add_bus_arguments", "add_host_arguments",
           "service_main", "setup_logging", "zenoh_config"]
