<!-- Bench-only nodelet plugin description for pcl_ros 1.7.5 as packaged by Debian.
     Debian's own XMLs (/usr/share/pcl_ros/plugins/nodelet/) name lib/libpcl_ros_*, which pluginlib
     cannot find; the libraries themselves are in the multiarch folder. Exported by
     bench/pcl_ros_pkg/package.xml (put bench/pcl_ros_pkg first on ROS_PACKAGE_PATH). -->
<class_libraries>
  <library path="libpcl_ros_features">
    <class name="pcl/BoundaryEstimation" type="BoundaryEstimation" base_class_type="nodelet::Nodelet"/>
    <class name="pcl/FPFHEstimation" type="FPFHEstimation" base_class_type="nodelet::Nodelet"/>
    <class name="pcl/FPFHEstimationOMP" type="FPFHEstimationOMP" base_class_type="nodelet::Nodelet"/>
    <class name="pcl/SHOTEstimation" type="SHOTEstimation" base_class_type="nodelet::Nodelet"/>
    <class name="pcl/SHOTEstimationOMP" type="SHOTEstimationOMP" base_class_type="nodelet::Nodelet"/>
    <class name="pcl/MomentInvariantsEstimation" type="MomentInvariantsEstimation" base_class_type="nodelet::Nodelet"/>
    <class name="pcl/NormalEstimationOMP" type="NormalEstimationOMP" base_class_type="nodelet::Nodelet"/>
    <class name="pcl/NormalEstimationTBB" type="NormalEstimationTBB" base_class_type="nodelet::Nodelet"/>
    <class name="pcl/NormalEstimation" type="NormalEstimation" base_class_type="nodelet::Nodelet"/>
    <class name="pcl/PFHEstimation" type="PFHEstimation" base_class_type="nodelet::Nodelet"/>
    <class name="pcl/PrincipalCurvaturesEstimation" type="PrincipalCurvaturesEstimation" base_class_type="nodelet::Nodelet"/>
    <class name="pcl/VFHEstimation" type="VFHEstimation" base_class_type="nodelet::Nodelet"/>
  </library>
  <library path="libpcl_ros_filters">
    <class name="pcl/PassThrough" type="PassThrough" base_class_type="nodelet::Nodelet"/>
    <class name="pcl/VoxelGrid" type="VoxelGrid" base_class_type="nodelet::Nodelet"/>
    <class name="pcl/ProjectInliers" type="ProjectInliers" base_class_type="nodelet::Nodelet"/>
    <class name="pcl/ExtractIndices" type="ExtractIndices" base_class_type="nodelet::Nodelet"/>
    <class name="pcl/StatisticalOutlierRemoval" type="StatisticalOutlierRemoval" base_class_type="nodelet::Nodelet"/>
    <class name="pcl/RadiusOutlierRemoval" type="RadiusOutlierRemoval" base_class_type="nodelet::Nodelet"/>
    <class name="pcl/CropBox" type="CropBox" base_class_type="nodelet::Nodelet"/>
  </library>
  <library path="libpcl_ros_segmentation">
    <class name="pcl/ExtractPolygonalPrismData" type="ExtractPolygonalPrismData" base_class_type="nodelet::Nodelet"/>
    <class name="pcl/EuclideanClusterExtraction" type="EuclideanClusterExtraction" base_class_type="nodelet::Nodelet"/>
    <class name="pcl/SACSegmentationFromNormals" type="SACSegmentationFromNormals" base_class_type="nodelet::Nodelet"/>
    <class name="pcl/SACSegmentation" type="SACSegmentation" base_class_type="nodelet::Nodelet"/>
    <class name="pcl/SegmentDifferences" type="SegmentDifferences" base_class_type="nodelet::Nodelet"/>
  </library>
  <library path="libpcl_ros_surface">
    <class name="pcl/MovingLeastSquares" type="MovingLeastSquares" base_class_type="nodelet::Nodelet"/>
    <class name="pcl/ConvexHull2D" type="ConvexHull2D" base_class_type="nodelet::Nodelet"/>
  </library>
</class_libraries>
