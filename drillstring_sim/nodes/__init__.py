"""The rig's ROS 2 nodes: plant (``drillstring-plant``), WOB setter (``drillstring-wob``) and
the launcher (``drillstring-rig``). Each ``main()`` wires a transport-free core to the
transport of :mod:`drillstring_common.ros.transport` (Cyclone DDS, or rclpy when importable).
"""
