<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>bearing_sim_ros</name>
  <version>0.1.0</version>
  <description>
    Virtual defective-bearing vibration sensor: a dynamic ball-bearing model with a localised outer-race
    defect (Hertzian contact, grease damping, RK4) streamed as housing acceleration, a condition-monitoring
    companion (envelope spectra, fault bands, damping ratio) and a model-discrepancy workflow.
  </description>
  <maintainer email="bearing-sim@example.org">bearing_sim_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- numba, mcap, mcap-ros2-support have no rosdep keys on all platforms: pip install -r requirements.txt -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
