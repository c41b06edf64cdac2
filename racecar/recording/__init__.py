"""Recording and replay: MCAP recordings, ROS 2 bags, replay onto the bus and offline comparison."""
