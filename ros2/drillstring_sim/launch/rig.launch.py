"""Start the rig's plant and PD controller as two ROS 2 nodes (``ros2 launch``).

    ros2 launch drillstring_sim rig.launch.py
    ros2 launch drillstring_sim rig.launch.py namespace:=rig2 torque_topic:=top_drive/torque \
        params_file:=/path/to/params.yaml

Both nodes get the same namespace and the same params file (keys ``/**/drillstring_plant`` and
``/**/drillstring_controller`` match in any namespace), and the torque command topic is
remapped in both, so the controller still drives the plant when it is renamed. Step the weight
on bit with ``ros2 run drillstring_sim wob 20kN --ros-args -r __ns:=/<namespace>``.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    share = get_package_share_directory("drillstring_sim")
    namespace = LaunchConfiguration("namespace")
    params_file = LaunchConfiguration("params_file")
    torque_topic = LaunchConfiguration("torque_topic")
    remappings = [("table_torque", torque_topic)]
    return LaunchDescription([
        DeclareLaunchArgument(
            "namespace", default_value="drillstring",
            description="namespace of both nodes and of their relative topics"),
        DeclareLaunchArgument(
            "params_file", default_value=os.path.join(share, "config", "paper.yaml"),
            description="ROS 2 parameters file for the plant and the controller"),
        DeclareLaunchArgument(
            "torque_topic", default_value="table_torque",
            description="topic of the rotary-table torque command (remapped in both nodes)"),
        Node(package="drillstring_sim", executable="plant", namespace=namespace,
             parameters=[params_file], remappings=remappings, output="screen"),
        Node(package="drillstring_control", executable="controller", namespace=namespace,
             parameters=[params_file], remappings=remappings, output="screen"),
    ])
