<!-- One NormalEstimation nodelet (normal estimation), loaded into an existing manager. Compose your own chain from these.
     Its parameters are read from its private namespace (~, i.e. <ns>/normals/...). -->
<launch>
  <arg name="manager"/>                       <!-- nodelet manager to load into -->
  <arg name="name" default="normals"/>
  <arg name="bond" default="true"/>           <!-- false: no bond (see tabletop.launch) -->
  <arg name="bond_flag" value="$(eval '' if str(bond).lower() in ('true', '1') else '--no-bond')"/>
  <arg name="lazy" default="true"/>           <!-- false: process even without listeners -->
  <arg name="approximate_sync" default="false"/>
  <arg name="debug_addresses" default="false"/>
  <arg name="input"/>
  <node pkg="nodelet" type="nodelet" name="$(arg name)" args="load tabletop_segmentation/NormalEstimation $(arg manager) $(arg bond_flag)" output="screen">
    <param name="lazy" value="$(arg lazy)"/>
    <param name="approximate_sync" value="$(arg approximate_sync)"/>
    <param name="debug_addresses" value="$(arg debug_addresses)"/>
    <remap from="~input" to="$(arg input)"/>
  </node>
</launch>
