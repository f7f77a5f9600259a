<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>drillstring_control</name>
  <!-- Keep equal to [project] version in the repository's pyproject.toml (a test checks). -->
  <version>0.1.0</version>
  <description>
    Rotary-table controllers (PD stick-slip suppression, constant torque) for the simulated
    drilling rig, as a ROS 2 Jazzy node. Thin ament_python wrapper around the repository's
    drillstring_control import package.
  </description>
  <maintainer email="maintainers@users.noreply.drillstringrig.example">drillstring-rig maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- The import package uses drillstring_sim (errors, argument checks, the ROS transport). -->
  <exec_depend>drillstring_sim</exec_depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <!-- the rclpy backend finds message classes by type name -->
  <exec_depend>rosidl_runtime_py</exec_depend>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- PyPI-only dependencies come in through drillstring_sim; see its package.xml. -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
