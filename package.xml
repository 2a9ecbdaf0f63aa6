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
  <!-- crb_stability.model.description (an arm from its URDF); PyPI's wheel is "pin". -->
  <exec_depend>pinocchio</exec_depend>
  <!-- The installed launch file imports them. -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <!-- pip-exec: rosbags mcap dask distributed lz4 backports.zstd -->
  <!-- No rosdep key known for these (stability_analyze's readers, stability_fleet and
       its jobs option, an MCAP's lz4 or zstd chunks): pip, pinned by requirements.txt and
       constraints.txt (rosbags brings lz4 and backports.zstd)
       (doc/deployment.md). test/test_layout.py checks this list against the imports. -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>std_srvs</test_depend>
  <test_depend>rosgraph_msgs</test_depend>
  <test_depend>launch_ros</test_depend>
  <!-- pip-test: skfuzzy -->
  <!-- scikit-fuzzy, the inference's test reference: no rosdep key, pip (doc/deployment.md). -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
