<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>crb_stability</name>
  <version>0.1.0</version>
  <description>
    Joint-by-joint stability monitor for the ABB CRB 15000 (GoFa): a flexible-joint simulator
    node and a Mamdani fuzzy stability monitor after Mustary et al., Computers 2023, 12, 190.
  </description>
  <maintainer email="crb-stability@example.com">crb_stability developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- rosbags and mcap (stability_analyze) have no rosdep key: pip, see doc/deployment.md. -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <!-- scikit-fuzzy, the inference's test reference: no rosdep key, pip (doc/deployment.md). -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
