<?xml version="1.0"?>
<package format="3">
  <name>hfsd</name>
  <version>0.1.0</version>
  <description>
    Free-space (drivable ground) and obstacle detection in LiDAR point clouds with
    height change features (H-FSD): spherical projection, Scharr surface normals and a
    height filter, as a nodelet with zero-copy ground/obstacle outputs.
  </description>
  <maintainer email="maintainers@hfsd.invalid">hfsd maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>

  <depend>roscpp</depend>
  <depend>nodelet</depend>
  <depend>nodelet_topic_tools</depend>
  <depend>pluginlib</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>pcl_msgs</depend>
  <depend>tf2</depend>
  <depend>tf2_ros</depend>
  <depend>tf2_eigen</depend>
  <depend>message_filters</depend>
  <depend>pcl_conversions</depend>
  <depend>dynamic_reconfigure</depend>
  <depend>diagnostic_updater</depend>
  <depend>libpcl-all-dev</depend>
  <depend>libopencv-dev</depend>
  <depend>eigen</depend>
  <!-- the Python module hfsd (cmake/python.cmake) -->
  <build_depend>pybind11-dev</build_depend>
  <build_depend>python3-dev</build_depend>
  <depend>python3-numpy</depend>

  <test_depend>rostest</test_depend>
  <test_depend>gtest</test_depend>
  <test_depend>rosgraph_msgs</test_depend>
  <test_depend>roslaunch</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-matplotlib</test_depend>

  <!-- launch/demo.launch starts rviz; launch/pcl_chain.launch loads pcl/VoxelGrid -->
  <exec_depend>rviz</exec_depend>
  <exec_depend>pcl_ros</exec_depend>
  <test_depend>pcl_ros</test_depend>

  <export>
    <nodelet plugin="${prefix}/nodelets.xml"/>
  </export>
</package>
