<!-- Replays a bag (sim time, rosbag play -clock) through the tabletop pipeline in a robot frame,
     optionally fusing views.
       rosrun tabletop_segmentation tabletop_make_bag -out /tmp/tabletop_demo.bag -camera moving -views 4 -frames 12
       roslaunch tabletop_segmentation replay.launch bag:=/tmp/tabletop_demo.bag accumulate:=true rviz:=true
     (options of tabletop_make_bag take two dashes.)
     Nodes, all in one manager /$(arg ns)/manager:
       transformer   tabletop_segmentation/CloudTransformer  $(arg input) -> ~output in $(arg target_frame)
                     (absent when target_frame is empty: the pipeline then runs in the cloud's frame;
                     with composite:=false it is tabletop.launch's own, in front of the chain's voxel grid;
                     with gate:=composite the composite moves the clouds itself, ~target_frame)
       segmentation  tabletop_segmentation/TabletopSegmentation (tabletop.launch, composite) on it:
                     /$(arg ns)/objects, labels, centroids, markers ... in $(arg target_frame)
                     (composite:=false: the step chain of tabletop.launch instead, same outputs)
       accumulator   tabletop_segmentation/CloudAccumulator (accumulate:=true): the last $(arg max_views)
                     views fused in $(arg target_frame) -> /$(arg ns)/accumulator/output
       fused_segmentation  a second composite on the fused cloud -> /$(arg ns)/fused_segmentation/objects ...
     In a robot frame the table's up axis is known: plane axis_mode fixed, axis $(arg up_x) $(arg up_y) $(arg up_z). -->
<launch>
  <arg name="bag" default="/tmp/tabletop_demo.bag"/>
  <arg name="play" default="true"/>            <!-- false: do not start rosbag play (play it yourself, with -clock) -->
  <arg name="rate" default="1.0"/>             <!-- playback rate factor -->
  <arg name="loop" default="false"/>           <!-- rosbag play -l -->
  <arg name="wait_for_subscribers" default="false"/>  <!-- rosbag play -wait-for-subscribers -->
  <arg name="paused" default="false"/>         <!-- rosbag play -pause: start with service /player/pause_playback -->
  <arg name="input" default="/camera/depth_registered/points"/>
  <arg name="target_frame" default="base_link"/>  <!-- "" = the cloud's own frame (plane axis estimated) -->
  <arg name="tf_timeout" default="0.3"/>       <!-- wall seconds to wait for a transform -->
  <arg name="tf_cache_time" default="30.0"/>   <!-- seconds of tf history each buffer keeps -->
  <arg name="up_x" default="0.0"/>
  <arg name="up_y" default="0.0"/>
  <arg name="up_z" default="1.0"/>
  <arg name="accumulate" default="false"/>
  <arg name="max_views" default="3"/>          <!-- 0 = all views since ~reset -->
  <arg name="leaf_size" default="0.005"/>      <!-- m, fusion voxel -->
  <arg name="config" default="$(find tabletop_segmentation)/config/tabletop.yaml"/>
  <arg name="ns" default="tabletop"/>
  <arg name="lazy" default="true"/>
  <arg name="rviz" default="false"/>
  <arg name="composite" default="true"/>       <!-- false: the stage chain instead of the composite -->
  <arg name="approximate_sync" default="false"/>  <!-- accepted for older launch files; unused by the step chain -->
  <arg name="gate" default="transformer"/>     <!-- composite only: transformer = a CloudTransformer nodelet in front
                                                    of it; composite = its own ~target_frame (tabletop.launch's
                                                    target_frame). The chain always gets tabletop.launch's. -->

  <arg name="is_composite" value="$(eval str(composite).lower() in ('true', '1'))"/>
  <!-- replay's own transformer (composite, gate transformer); otherwise tabletop.launch's target_frame -->
  <arg name="transform" value="$(eval target_frame != '' and gate == 'transformer' and is_composite)"/>
  <arg name="pipeline_frame" value="$(eval '' if transform else target_frame)"/>
  <arg name="loop_flag" value="$(eval '-l' if str(loop).lower() in ('true', '1') else '')"/>
  <arg name="wait_flag" value="$(eval '--wait-for-subscribers' if str(wait_for_subscribers).lower() in ('true', '1') else '')"/>
  <arg name="pause_flag" value="$(eval '--pause' if str(paused).lower() in ('true', '1') else '')"/>

  <param name="/use_sim_time" value="true"/>
  <node if="$(arg play)" pkg="rosbag" type="play" name="player" output="screen"
        args="--clock -q -r $(arg rate) $(arg loop_flag) $(arg wait_flag) $(arg pause_flag) $(arg bag)"/>

  <include file="$(find tabletop_segmentation)/launch/tabletop.launch">
    <arg name="ns" value="$(arg ns)"/>
    <arg name="composite" value="$(arg composite)"/>
    <arg name="approximate_sync" value="$(arg approximate_sync)"/>
    <arg name="config" value="$(arg config)"/>
    <arg name="lazy" value="$(arg lazy)"/>
    <arg name="input" value="$(eval 'transformer/output' if transform else input)"/>
    <arg name="target_frame" value="$(arg pipeline_frame)"/>
    <arg name="tf_timeout" value="$(arg tf_timeout)"/>
    <arg name="tf_cache_time" value="$(arg tf_cache_time)"/>
    <arg name="up_x" value="$(arg up_x)"/>
    <arg name="up_y" value="$(arg up_y)"/>
    <arg name="up_z" value="$(arg up_z)"/>
  </include>

  <group ns="$(arg ns)">
    <node if="$(arg transform)" pkg="nodelet" type="nodelet" name="transformer" output="screen"
          args="load tabletop_segmentation/CloudTransformer /$(arg ns)/manager">
      <param name="target_frame" value="$(arg target_frame)"/>
      <param name="tf_timeout" value="$(arg tf_timeout)"/>
      <param name="tf_cache_time" value="$(arg tf_cache_time)"/>
      <param name="lazy" value="$(arg lazy)"/>
      <remap from="~input" to="$(arg input)"/>
    </node>
    <!-- In the robot frame the up axis is known (tabletop.launch sets it when it gets the target frame). -->
    <group if="$(arg transform)">
      <param name="segmentation/plane/axis_mode" value="fixed"/>
      <param name="segmentation/plane/axis_x" value="$(arg up_x)"/>
      <param name="segmentation/plane/axis_y" value="$(arg up_y)"/>
      <param name="segmentation/plane/axis_z" value="$(arg up_z)"/>
    </group>

    <group if="$(arg accumulate)">
      <node pkg="nodelet" type="nodelet" name="accumulator" output="screen"
            args="load tabletop_segmentation/CloudAccumulator /$(arg ns)/manager">
        <param name="fixed_frame" value="$(eval target_frame if target_frame != '' else 'base_link')"/>
        <param name="tf_timeout" value="$(arg tf_timeout)"/>
        <param name="tf_cache_time" value="$(arg tf_cache_time)"/>
        <param name="max_views" value="$(arg max_views)"/>
        <param name="leaf_size" value="$(arg leaf_size)"/>
        <remap from="~input" to="$(arg input)"/>
      </node>
      <rosparam command="load" file="$(arg config)" ns="fused_segmentation"/>
      <param name="fused_segmentation/plane/axis_mode" value="fixed"/>
      <param name="fused_segmentation/plane/axis_x" value="$(arg up_x)"/>
      <param name="fused_segmentation/plane/axis_y" value="$(arg up_y)"/>
      <param name="fused_segmentation/plane/axis_z" value="$(arg up_z)"/>
      <include file="$(find tabletop_segmentation)/launch/stage_segmentation.launch">
        <arg name="manager" value="/$(arg ns)/manager"/>
        <arg name="name" value="fused_segmentation"/>
        <arg name="input" value="accumulator/output"/>
        <arg name="lazy" value="$(arg lazy)"/>
        <arg name="outputs_public" value="false"/>
      </include>
    </group>

    <node if="$(arg rviz)" pkg="rviz" type="rviz" name="replay_rviz"
          args="-d $(find tabletop_segmentation)/rviz/tabletop.rviz -f $(eval target_frame if target_frame != '' else 'camera_rgb_optical_frame')"/>
  </group>
</launch>
