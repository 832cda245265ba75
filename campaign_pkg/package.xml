<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>campaign_pkg</name>
  <version>0.1.0</version>
  <description>A headless flight runner (the simulator, planner and NMPC cores in one process, in the nodes' lockstep order, no DDS) and Ray campaigns of many seeded flights, scored into one report.</description>
  <maintainer email="maintainers@quadrotor-nmpc.dev">Quadrotor NMPC maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>core_pkg</exec_depend>
  <exec_depend>sim_pkg</exec_depend>
  <exec_depend>planner_pkg</exec_depend>
  <exec_depend>mpc_pkg</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
