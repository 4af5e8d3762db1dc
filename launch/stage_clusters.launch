<!-- One EuclideanClusters nodelet (Euclidean clusters), loaded into an existing manager. Compose your own chain from these.
     Its parameters are read from its private namespace (~, i.e. <ns>/clusters/...). -->
<launch>
  <arg name="manager"/>                       <!-- nodelet manager to load into -->
  <arg name="name" default="clusters"/>
  <arg name="bond" default="true"/>           <!-- false: no bond (see tabletop.launch) -->
  <arg name="bond_flag" value="$(eval '' if str(bond).lower() in ('true', '1') else '--no-bond')"/>
  <arg name="lazy" default="true"/>           <!-- false: process even without listeners -->
  <arg name="approximate_sync" default="false"/>
  <arg name="debug_addresses" default="false"/>
  <arg name="input"/>                         <!-- the prism stage's output -->
  <arg name="table"/>                         <!-- the hull stage's table -->
  <arg name="full_resolution" default=""/>    <!-- full-resolution input cloud; empty: labels refer to ~input -->
  <arg name="outputs_public" default="true"/> <!-- true: final outputs in the namespace (objects, labels...), not ~ -->
  <node pkg="nodelet" type="nodelet" name="$(arg name)" args="load tabletop_segmentation/EuclideanClusters $(arg manager) $(arg bond_flag)" output="screen">
    <param name="lazy" value="$(arg lazy)"/>
    <param name="approximate_sync" value="$(arg approximate_sync)"/>
    <param name="debug_addresses" value="$(arg debug_addresses)"/>
    <param name="use_full_resolution" value="$(eval full_resolution != '')"/>
    <remap if="$(eval full_resolution != '')" from="~full_resolution" to="$(arg full_resolution)"/>
    <remap from="~input" to="$(arg input)"/>
    <remap from="~table" to="$(arg table)"/>
    <remap if="$(arg outputs_public)" from="~objects" to="objects"/>
    <remap if="$(arg outputs_public)" from="~biggest" to="biggest"/>
    <remap if="$(arg outputs_public)" from="~labels" to="labels"/>
    <remap if="$(arg outputs_public)" from="~centroids" to="centroids"/>
    <remap if="$(arg outputs_public)" from="~biggest_centroid" to="biggest_centroid"/>
    <remap if="$(arg outputs_public)" from="~markers" to="markers"/>
  </node>
</launch>
