<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>lwr_hybrid_control</name>
  <version>0.1.0</version>
  <description>
    Unified impedance and hybrid force-position control with kinestatic filtering for a
    torque-controlled 7-DOF arm (simulated DLR/KUKA LWR4), after Gonzales Marin and Weitschat.
    Nodes: a MuJoCo simulator with elastic joints, the controller, and a cyclic trajectory.
  </description>
  <maintainer email="maintainers@lwr-hybrid-control.invalid">lwr_hybrid_control maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <!-- ros_scene: /tf and /tf_static for RViz (not in the PyPI wheels; without it they are skipped) -->
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <!-- not in the public rosdep index: rosdep.yaml of this repository maps it to pip (docs/install.md) -->
  <exec_depend>python3-mujoco</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- the experiments' MCAP recordings and the live view; rosdep.yaml maps it to pip -->
  <exec_depend>python3-foxglove-sdk</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
