<!-- Bench-only nodelet plugin description for pcl_ros 1.7.5 as packaged by Debian.
     Debian's own XMLs (/usr/share/pcl_ros/plugins/nodelet/) name lib/libpcl_ros_*, which pluginlib
     cannot find; the libraries themselves are in the multiarch folder. Exported by
     bench/pcl_ros_pkg/package.xml (bench/run puts bench/pcl_ros_pkg on ROS_PACKAGE_PATH).
     The classes are the same (same library, same type), renamed pcl/X -> pcl_bench/X: with the same
     names pluginlib kept pcl_ros's own, broken, entries whatever the ROS_PACKAGE_PATH order. -->
<class_libraries>
  <library path="libpcl_ros_features">
    <class name="pcl_bench/BoundaryEstimation" type="BoundaryEstimation" base_class_type="nodelet::Nodelet"/>
    <class name="pcl_bench/FPFHEstimation" type="FPFHEstimation" base_class_type="nodelet::Nodelet"/>
    <class name="pcl_bench/FPFHEstimationOMP" type="FPFHEstimationOMP" base_class_type="nodelet::Nodelet"/>
    <class name="pcl_bench/SHOTEstimation" type="SHOTEstimation" base_class_type="nodelet::Nodelet"/>
    <class name="pcl_bench/SHOTEstimationOMP" type="SHOTEstimationOMP" base_class_type="nodelet::Nodelet"/>
    <class name="pcl_bench/MomentInvariantsEstimation" type="MomentInvariantsEstimation" base_class_type="nodelet::Nodelet"/>
    <class name="pcl_bench/NormalEstimationOMP" type="NormalEstimationOMP" base_class_type="nodelet::Nodelet"/>
    <class name="pcl_bench/NormalEstimationTBB" type="NormalEstimationTBB" base_class_type="nodelet::Nodelet"/>
    <class name="pcl_bench/NormalEstimation" type="NormalEstimation" base_class_type="nodelet::Nodelet"/>
    <class name="pcl_bench/PFHEstimation" type="PFHEstimation" base_class_type="nodelet::Nodelet"/>
    <class name="pcl_bench/PrincipalCurvaturesEstimation" type="PrincipalCurvaturesEstimation" base_class_type="nodelet::Nodelet"/>
    <class name="pcl_bench/VFHEstimation" type="VFHEstimation" base_class_type="nodelet::Nodelet"/>
  </library>
  <library path="libpcl_ros_filters">
    <class name="pcl_bench/PassThrough" type="PassThrough" base_class_type="nodelet::Nodelet"/>
    <class name="pcl_bench/VoxelGrid" type="VoxelGrid" base_class_type="nodelet::Nodelet"/>
    <class name="pcl_bench/ProjectInliers" type="ProjectInliers" base_class_type="nodelet::Nodelet"/>
    <class name="pcl_bench/ExtractIndices" type="ExtractIndices" base_class_type="nodelet::Nodelet"/>
    <class name="pcl_bench/StatisticalOutlierRemoval" type="StatisticalOutlierRemoval" base_class_type="nodelet::Nodelet"/>
    <class name="pcl_bench/RadiusOutlierRemoval" type="RadiusOutlierRemoval" base_class_type="nodelet::Nodelet"/>
    <class name="pcl_bench/CropBox" type="CropBox" base_class_type="nodelet::Nodelet"/>
  </library>
  <library path="libpcl_ros_segmentation">
    <class name="pcl_bench/ExtractPolygonalPrismData" type="ExtractPolygonalPrismData" base_class_type="nodelet::Nodelet"/>
    <class name="pcl_bench/EuclideanClusterExtraction" type="EuclideanClusterExtraction" base_class_type="nodelet::Nodelet"/>
    <class name="pcl_bench/SACSegmentationFromNormals" type="SACSegmentationFromNormals" base_class_type="nodelet::Nodelet"/>
    <class name="pcl_bench/SACSegmentation" type="SACSegmentation" base_class_type="nodelet::Nodelet"/>
    <class name="pcl_bench/SegmentDifferences" type="SegmentDifferences" base_class_type="nodelet::Nodelet"/>
  </library>
  <library path="libpcl_ros_surface">
    <class name="pcl_bench/MovingLeastSquares" type="MovingLeastSquares" base_class_type="nodelet::Nodelet"/>
    <class name="pcl_bench/ConvexHull2D" type="ConvexHull2D" base_class_type="nodelet::Nodelet"/>
  </library>
</class_libraries>
