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

  <!-- errors, checks, measurement and torque types, the ROS plumbing of the node -->
  <exec_depend>drillstring_common</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
