<!-- One TabletopSegmentation nodelet (composite (whole pipeline)), loaded into an existing manager. Compose your own chain from these.
     Its parameters are read from its private namespace (~, i.e. <ns>/segmentation/...). -->
<launch>
  <arg name="manager"/>                       <!-- nodelet manager to load into -->
  <arg name="name" default="segmentation"/>
  <arg name="bond" default="true"/>           <!-- false: no bond (see tabletop.launch) -->
  <arg name="bond_flag" value="$(eval '' if str(bond).lower() in ('true', '1') else '--no-bond')"/>
  <arg name="lazy" default="true"/>           <!-- false: process even without listeners -->
  <arg name="approximate_sync" default="false"/>
  <arg name="debug_addresses" default="false"/>
  <arg name="input"/>
  <arg name="point_type" default="auto"/>
  <arg name="outputs_public" default="true"/>
  <node pkg="nodelet" type="nodelet" name="$(arg name)" args="load tabletop_segmentation/TabletopSegmentation $(arg manager) $(arg bond_flag)" output="screen">
    <param name="lazy" value="$(arg lazy)"/>
    <param name="approximate_sync" value="$(arg approximate_sync)"/>
    <param name="debug_addresses" value="$(arg debug_addresses)"/>
    <param name="point_type" value="$(arg point_type)"/>
    <remap from="~input" to="$(arg input)"/>
    <remap if="$(arg outputs_public)" from="~objects" to="objects"/>
    <remap if="$(arg outputs_public)" from="~biggest" to="biggest"/>
    <remap if="$(arg outputs_public)" from="~labels" to="labels"/>
    <remap if="$(arg outputs_public)" from="~centroids" to="centroids"/>
    <remap if="$(arg outputs_public)" from="~biggest_centroid" to="biggest_centroid"/>
    <remap if="$(arg outputs_public)" from="~markers" to="markers"/>
    <remap if="$(arg outputs_public)" from="~collision_scene" to="collision_scene"/>
    <remap if="$(arg outputs_public)" from="~mesh_markers" to="mesh_markers"/>
    <remap if="$(arg outputs_public)" from="~label_image" to="label_image"/>
    <remap if="$(arg outputs_public)" from="~segment" to="segment"/>
  </node>
</launch>
