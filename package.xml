<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>neony_ros</name>
  <version>0.1.0</version>
  <description>
    A simulated infant humanoid (MuJoCo) learning to reach and to walk, reproducing the
    "Trying anyways" model: frustration drives exploration and the elation of new control
    makes the robot ignore negative outcomes for a while.
  </description>
  <maintainer email="neony@example.com">neony_ros developers</maintainer>
  <license>Apache-2.0</license>

  <!-- Declared alike in requirements.txt (PyPI, pinned), setup.py (read from it) and here
       (ROS packages and rosdep keys); test/test_dependencies.py checks the three agree with
       what the code imports. -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pil</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-psutil</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-mujoco-pip</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>
  <exec_depend>python3-lz4</exec_depend>
  <!-- rosbags (PyPI rosbags==0.11.9, requirements.txt): decodes bag messages of types that are
       not installed from the bag's own definitions; also used by the tests. -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- visualization_msgs: the sim's /neony/scene (MarkerArray). foxglove-sdk (PyPI
       foxglove-sdk==0.30.3): viewer_node's Foxglove WebSocket server. -->
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>

  <!-- Optional extras (setup.py gym, ray, analysis), pinned in requirements-test.txt. -->
  <test_depend>python3-gymnasium-pip</test_depend>
  <test_depend>python3-ray-pip</test_depend>
  <test_depend>python3-pandas</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-pytest-rerunfailures</test_depend>
  <test_depend>python3-mcap-ros2-support-pip</test_depend>
  <test_depend>python3-websockets</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
