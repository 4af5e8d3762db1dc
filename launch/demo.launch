<!-- Demo: a point cloud file (or a directory of them) -> tabletop segmentation -> optional RViz.
     roslaunch tabletop_segmentation demo.launch file:=/path/to/scene.pcd rviz:=true
     Without file:=, the package's own synthetic scene (seed 7, as scripts/demo's); generated:SEED
     picks another (the scene that tabletop_make_scene writes for that seed). -->
<launch>
  <arg name="file" default="generated:7"/>
  <arg name="frame_id" default="camera_rgb_optical_frame"/>
  <arg name="rate" default="1.0"/>        <!-- Hz; 0 = each file once, latched -->
  <arg name="loop" default="true"/>
  <arg name="composite" default="false"/>
  <arg name="rviz" default="false"/>
  <arg name="lazy" default="true"/>

  <node pkg="tabletop_segmentation" type="tabletop_manager" name="tabletop_manager" output="screen"/>
  <node pkg="nodelet" type="nodelet" name="cloud_file_source" args="load tabletop_segmentation/CloudFileSource /tabletop_manager" output="screen">
    <param name="file" value="$(arg file)"/>
    <param name="frame_id" value="$(arg frame_id)"/>
    <param name="rate" value="$(arg rate)"/>
    <param name="loop" value="$(arg loop)"/>
  </node>
  <include file="$(find tabletop_segmentation)/launch/tabletop.launch">
    <arg name="input" value="/cloud_file_source/output"/>
    <arg name="manager" value="/tabletop_manager"/>
    <arg name="composite" value="$(arg composite)"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="rviz_fixed_frame" value="$(arg frame_id)"/>  <!-- no tf here: the file's own frame -->
    <arg name="lazy" value="$(arg lazy)"/>
  </include>
</launch>
