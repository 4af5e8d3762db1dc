<library path="lib/libtabletop_nodelets">
  <class name="tabletop_segmentation/Step" type="tabletop::StepNodelet" base_class_type="nodelet::Nodelet">
    <description>One step of a step list (~step_type: voxel_grid, crop, passthrough, outlier_removal, normals, plane, hull, prism, clusters; parameters in the private namespace): ~input -> ~output, carrying in process what earlier steps provided; with ~final the final outputs (~objects, ~labels, ~markers, ...). tabletop_pipeline_loader loads a list as a chain of them.</description>
  </class>
  <class name="tabletop_segmentation/VoxelGrid" type="tabletop::VoxelGridNodelet" base_class_type="nodelet::Nodelet">
    <description>Voxel grid: ~input (PointCloud2: xyz, xyzrgb or xyzi) -> ~output (one point per voxel).</description>
  </class>
  <class name="tabletop_segmentation/CropBox" type="tabletop::CropBoxNodelet" base_class_type="nodelet::Nodelet">
    <description>Crop box / passthrough: ~input -> ~output (points inside, or outside, an axis-aligned box).</description>
  </class>
  <class name="tabletop_segmentation/NormalEstimation" type="tabletop::NormalEstimationNodelet" base_class_type="nodelet::Nodelet">
    <description>Surface normals: ~input -> ~output (PointNormal, PointXYZRGBNormal or PointXYZINormal).</description>
  </class>
  <class name="tabletop_segmentation/TablePlane" type="tabletop::TablePlaneNodelet" base_class_type="nodelet::Nodelet">
    <description>Table plane by normal-parallel-plane RANSAC: ~input -> ~inliers, ~model, ~output, ~table.</description>
  </class>
  <class name="tabletop_segmentation/TableHull" type="tabletop::TableHullNodelet" base_class_type="nodelet::Nodelet">
    <description>Convex hull of the table: ~input (table points) + ~table -> ~polygon, ~output, ~table.</description>
  </class>
  <class name="tabletop_segmentation/PolygonalPrism" type="tabletop::PolygonalPrismNodelet" base_class_type="nodelet::Nodelet">
    <description>Points above the table inside its hull: ~input + ~table -> ~output, ~indices.</description>
  </class>
  <class name="tabletop_segmentation/EuclideanClusters" type="tabletop::EuclideanClustersNodelet" base_class_type="nodelet::Nodelet">
    <description>Objects: ~input (prism points) + ~table [+ ~full_resolution] -> ~objects, ~biggest, ~labels, ~centroids, ~biggest_centroid, ~markers.</description>
  </class>
  <class name="tabletop_segmentation/TabletopSegmentation" type="tabletop::TabletopSegmentationNodelet" base_class_type="nodelet::Nodelet">
    <description>The whole pipeline in one nodelet: ~input -> the outputs of the chain.</description>
  </class>
  <class name="tabletop_segmentation/CloudFileSource" type="tabletop::CloudFileSourceNodelet" base_class_type="nodelet::Nodelet">
    <description>Publishes a PCD / PLY file (or a directory of them) on ~output, at a rate or once latched.</description>
  </class>
</library>
