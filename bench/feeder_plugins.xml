<!-- Bench-only: the benchmark driver as a nodelet (bench/src/feeder_nodelet.cpp), for
     bench/run with feed manager. Exported by bench/pcl_ros_pkg/package.xml, which bench/run puts on
     ROS_PACKAGE_PATH; the library is built into the build's devel/lib. -->
<library path="lib/libtabletop_bench_feeder">
  <class name="tabletop_bench/Feeder" type="tabletop::bench::FeederNodelet" base_class_type="nodelet::Nodelet">
    <description>Benchmark driver in the manager measured (feeds scenes, records result latencies).</description>
  </class>
</library>
