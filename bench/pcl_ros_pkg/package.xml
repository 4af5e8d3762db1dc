<?xml version="1.0"?>
<!-- Bench-only manifest (never built, never installed): exports ../pcl_ros_plugins.xml so that
     pluginlib finds pcl_ros's nodelets in Debian's libraries, and ../feeder_plugins.xml (the
     benchmark driver as a nodelet, bench/run with feed manager). bench/run puts this folder first on
     ROS_PACKAGE_PATH. -->
<package format="2">
  <name>bench_pcl_ros_plugins</name>
  <version>0.0.0</version>
  <description>Benchmark helper: pcl_ros nodelet plugin paths for Debian's pcl_ros packages.</description>
  <maintainer email="nobody@example.com">tabletop_segmentation developers</maintainer>
  <license>BSD</license>
  <exec_depend>nodelet</exec_depend>
  <export>
    <nodelet plugin="${prefix}/../pcl_ros_plugins.xml"/>
    <nodelet plugin="${prefix}/../feeder_plugins.xml"/>
  </export>
</package>
