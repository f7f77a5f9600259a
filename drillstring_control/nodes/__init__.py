"""ROS 2 node of the controller: ``drillstring-controller`` (node ``drillstring_controller``)."""
