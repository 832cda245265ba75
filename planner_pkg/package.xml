<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>planner_pkg</name>
  <version>0.1.0</version>
  <description>HLT* (hierarchical Lazy Theta*) global planner for 3D voxel maps, with flat A* and Lazy Theta* baselines, and its ROS 2 node.</description>
  <maintainer email="maintainers@quadrotor-nmpc.dev">Quadrotor NMPC maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- Python headers for the optional compiled line-of-sight kernel (setup.py; pure Python without) -->
  <build_depend>python3-dev</build_depend>

  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>msgs_pkg</exec_depend>
  <exec_depend>core_pkg</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>sim_pkg</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
