"""The rig's shared vocabulary and ROS plumbing, below the control laws and the simulator.

* :mod:`~drillstring_common.errors` the exception tree; :mod:`~drillstring_common.checks`
  argument checks; :mod:`~drillstring_common.timebase` integer-nanosecond time;
  :mod:`~drillstring_common.torque` torque-input types; :mod:`~drillstring_common.measurement`
  what a controller sees.
* :mod:`drillstring_common.ros`: transports (Cyclone DDS, rclpy), messages, names, QoS, ROS
  arguments and parameter files, parameters, logging, the node runner and real-time set-up,
  and the rig's own node and topic names (:mod:`drillstring_common.ros.topics`).

It imports nothing of :mod:`drillstring_control` or :mod:`drillstring_sim`
(``tests/test_layers.py``).
"""
