<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>drillstring_common</name>
  <!-- Keep equal to [project] version in the repository's pyproject.toml (a test checks). -->
  <version>0.1.0</version>
  <description>
    Shared layer of the simulated drilling rig: errors, argument checks, time base, torque and
    measurement types, and the ROS 2 plumbing every node wires to (rclpy and Cyclone DDS
    transports, messages, names, QoS, ROS arguments, parameter files and services, logging,
    the node runner). Thin ament_python wrapper around the repository's drillstring_common
    import package.
  </description>
  <maintainer email="maintainers@users.noreply.drillstringrig.example">drillstring-rig maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- the rclpy backend: rclpy, the message packages it loads by type name -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosidl_runtime_py</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <!-- parameter services and events, /rosout records -->
  <exec_depend>rcl_interfaces</exec_depend>

  <!-- Python libraries with rosdep keys (rosdistro rosdep/python.yaml). -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- progress bars on a terminal (drillstring_common/progress.py) -->
  <exec_depend>python3-tqdm</exec_depend>
  <!--
    PyPI-only dependencies, not declared here because rosdep has no keys for them:
    rosbags (Jazzy message definitions, type hashes) and cyclonedds==11.0.1 (the Python
    binding behind the DDS backend; the ROS package named "cyclonedds" is the C library).
      pip install -r <(python3 ros2/python_deps.py)
    into the workspace's venv (see ros2/README.md).
  -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
