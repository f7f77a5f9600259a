"""ROS 2 plumbing shared by every node: names, QoS, message types, transports."""
