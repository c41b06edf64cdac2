"""`python -m services.ros2_bridge`: the ROS 2 bridge as a process."""
from runtime.bus import service_main
from services.ros2_bridge.node import DESCRIPTION, add_arguments, configure, run

raise SystemExit(service_main("ros2_bridge", DESCRIPTION, add_arguments, configure, run))
