<library path="lib/libtabletop_frames_nodelets">
  <class name="tabletop_segmentation/CloudTransformer" type="tabletop::CloudTransformerNodelet" base_class_type="nodelet::Nodelet">
    <description>~input (PointCloud2) -> ~output: the cloud transformed with tf2 into ~target_frame at its stamp (bounded wait ~tf_timeout); frames without a transform are dropped and counted.</description>
  </class>
  <class name="tabletop_segmentation/CloudAccumulator" type="tabletop::CloudAccumulatorNodelet" base_class_type="nodelet::Nodelet">
    <description>~input views -> ~output: the voxel-merged fusion of the last ~max_views views (0 = all since ~reset) in ~fixed_frame; services ~reset (std_srvs/Empty), ~publish (std_srvs/Trigger).</description>
  </class>
</library>
