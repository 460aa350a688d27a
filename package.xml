<?xml version="1.0"?>
<package format="3">
  <name>ur5_block_sorter</name>
  <version>0.1.0</version>
  <description>
    A UR5 arm sorts building blocks: YOLO detection fused with a ZED point cloud,
    a singularity-robust differential-kinematics planner in C++/Eigen, a client
    cascade vision -> movement -> robot, and a PyBullet simulation over ROS 1.
  </description>
  <maintainer email="maintainers@users.noreply.github.com">ur5_block_sorter maintainers</maintainer>
  <license>MIT</license>

  <buildtool_depend>catkin</buildtool_depend>

  <build_depend>message_generation</build_depend>
  <build_depend>eigen</build_depend>
  <build_depend>pybind11-dev</build_depend>
  <build_depend>python3-dev</build_depend>

  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>trajectory_msgs</depend>

  <exec_depend>message_runtime</exec_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>rosbag</exec_depend>
  <exec_depend>roslaunch</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>rosservice</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-sklearn</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pil</exec_depend>
  <exec_depend>python3-psutil</exec_depend>
  <!-- Without a rosdep key here, from pip (scripts/setup installs them into .venv, pinned in
       requirements.txt beside the versions of the ones above): torch (the detector), pybullet
       (the simulation), manifold3d (the block models' shells), pybind11 (the build of the C++ module). -->

  <test_depend>rostest</test_depend>
  <test_depend>python3-pytest</test_depend>
</package>
