<?xml version="1.0"?>
<package format="3">
  <name>tabletop_segmentation</name>
  <version>0.1.0</version>
  <description>
    Finds the table and the objects on it in RGB-D point clouds: a ROS-free core, offline tools,
    and a suite of zero-copy nodelets (voxel grid, crop, normals, table plane, hull, prism,
    clusters) tunable at runtime with dynamic_reconfigure.
  </description>
  <maintainer email="dev@tabletop-segmentation.invalid">tabletop_segmentation developers</maintainer>
  <license>BSD</license>

  <buildtool_depend>catkin</buildtool_depend>

  <depend>roscpp</depend>
  <depend>nodelet</depend>
  <depend>bondcpp</depend>
  <depend>nodelet_topic_tools</depend>
  <depend>pluginlib</depend>
  <depend>dynamic_reconfigure</depend>
  <depend>pcl_conversions</depend>
  <depend>pcl_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>shape_msgs</depend>
  <depend>actionlib</depend>
  <depend>actionlib_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>message_filters</depend>
  <depend>tf2</depend>
  <depend>tf2_msgs</depend>
  <depend>tf2_ros</depend>
  <depend>tf2_eigen</depend>
  <depend>diagnostic_updater</depend>
  <depend>rosbag</depend>
  <depend>libpcl-all-dev</depend>
  <depend>yaml-cpp</depend>
  <depend>eigen</depend>
  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>
  <exec_depend>rviz</exec_depend>  <!-- tabletop.launch / demo.launch rviz:=true -->
  <test_depend>rostest</test_depend>
  <test_depend>gtest</test_depend>

  <export>
    <nodelet plugin="${prefix}/nodelet_plugins.xml"/>
    <nodelet plugin="${prefix}/frames_plugins.xml"/>
  </export>
</package>
