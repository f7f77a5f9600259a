<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>drillstring_sim</name>
  <!-- Keep equal to [project] version in the repository's pyproject.toml (a test checks). -->
  <version>0.1.0</version>
  <description>
    Simulated drilling rig (Lin and Liu PD stick-slip paper) as ROS 2 Jazzy nodes: the
    drill-string plant, the weight-on-bit source, a rosbag2-compatible MCAP recorder and a
    replay node. Thin ament_python wrapper around the repository's drillstring_sim import package.
  </description>
  <maintainer email="maintainers@users.noreply.drillstringrig.example">drillstring-rig maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- the shared layer (ROS plumbing included) and the control laws the simulator and the
       launcher run (launch/rig.launch.py starts drillstring_control's controller) -->
  <exec_depend>drillstring_common</exec_depend>
  <exec_depend>drillstring_control</exec_depend>
  <!-- launch/rig.launch.py -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>

  <!-- Python libraries with rosdep keys (rosdistro rosdep/python.yaml). -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!--
    PyPI-only dependencies, not declared here because rosdep has no keys for them:
    mcap (MCAP writer/reader), rosbags (Jazzy message definitions, type hashes, CDR) and
    cyclonedds==11.0.1 (the Python binding behind the rig's own DDS backend; the ROS package
    named "cyclonedds" is the C library, not this binding), foxglove-sdk and websockets (the
    live views drillstring-foxglove and drillstring-console). Install them with pip, e.g.
      pip install -r <(python3 ros2/python_deps.py)
    into the workspace's venv (see ros2/README.md).
  -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
