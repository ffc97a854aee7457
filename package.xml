<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>dynsim_ros</name>
  <version>0.1.0</version>
  <description>
    Real-time simulated plants (liquid tanks, table suspension, aircraft pitch, LTI)
    with fixed-step real-time-compatible integrators, sensor and controller nodes
    for closed-loop and hardware-in-the-loop style testing.
  </description>
  <maintainer email="dev@dynsim-ros.invalid">dynsim_ros developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <!-- The standard simulation services on the clock node (doc/clock.md); without it
       the clock runs with its std_srvs services only and says so once. -->
  <exec_depend>simulation_interfaces</exec_depend>
  <!-- Plots (loop/simulate/report plot FILE); without it only plotting is refused. -->
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- Also used, with no rosdep key (pip, see doc/install.md): mcap (loop record,
       record, report) and fmpy (fmu_plant); without them only those features are
       refused, with one line saying how to install the library. -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>launch_testing</test_depend>
  <test_depend>ros2launch</test_depend>
  <test_depend>ros2param</test_depend>
  <test_depend>ros2run</test_depend>
  <test_depend>ros2topic</test_depend>
  <test_depend>ros2service</test_depend>
  <test_depend>ros2action</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
