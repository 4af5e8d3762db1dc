<!-- Tabletop segmentation: a chain of nodelets (or the composite nodelet) in one manager.
     Outputs, under /$(arg ns): objects (tabletop_segmentation/ObjectArray), biggest, labels,
     centroids, biggest_centroid, markers; every stage's intermediates under /$(arg ns)/<stage>/.
     Parameters: $(arg config), one section per stage.
     target_frame (default "": the cloud's own frame): the input is moved into it with tf2 at each
     cloud's stamp, waiting at most tf_timeout wall seconds (frames without a transform are dropped,
     warned about and counted in diagnostics); every output is then in target_frame, and the table
     plane uses the fixed up axis up_x up_y up_z (z up, e.g. base_link). The chain gets a
     CloudTransformer nodelet /$(arg ns)/transformer in its manager in front of the voxel grid
     (zero copy, the viewpoint moves with the cloud); the composite uses its own ~target_frame.
     viewpoint_frame: for clouds that arrive over the wire already moved (their viewpoint is lost:
     a PointCloud2 has none), the normal stage (or the composite) takes the viewpoint from tf2. -->
<launch>
  <arg name="input" default="/camera/depth_registered/points"/>  <!-- PointCloud2 -->
  <arg name="manager" default=""/>        <!-- empty: start a manager /$(arg ns)/manager; else the name of a running one to
                                             join, a global name ("my_manager" is /my_manager, not /$(arg ns)/my_manager) -->
  <arg name="config" default="$(find tabletop_segmentation)/config/tabletop.yaml"/>
  <arg name="pipeline" default=""/>       <!-- a step list (config/pipelines/*.yaml); "" = the default list -->
  <arg name="composite" default="false"/> <!-- true: one TabletopSegmentation nodelet instead of the chain -->
  <arg name="rviz" default="false"/>
  <arg name="use_sim_time" default="false"/>  <!-- true: sets /use_sim_time (a bag played with clock) -->
  <arg name="ns" default="tabletop"/>
  <arg name="point_type" default="auto"/> <!-- auto | xyz | xyzrgb | xyzi -->
  <arg name="lazy" default="true"/>
  <arg name="approximate_sync" default="false"/>  <!-- accepted for older launch files; the step chain has no synchronizer -->
  <arg name="debug_addresses" default="false"/>
  <!-- false: load the nodelets without a bond (nodelet load's no-bond option). A bond (per nodelet, two sides, 1 Hz
       heartbeats all on one topic) unloads a nodelet whose loader died and ends the loaders when the
       manager dies; the heartbeats cost the manager some CPU while idle. -->
  <arg name="bond" default="true"/>
  <arg name="bond_flag" value="$(eval '' if str(bond).lower() in ('true', '1') else '--no-bond')"/>
  <!-- ~queue_size of the stage that takes ~input (voxel grid or composite; not the transformer, whose
       frames wait for tf): 1 = latest wins. 5 (the stages' default) absorbs a short stall
       of the host without dropping frames; a backlog shows in each stage's diagnostics. -->
  <arg name="input_queue_size" default="5"/>
  <arg name="target_frame" default=""/>   <!-- "" = the cloud's own frame (plane axis estimated) -->
  <!-- RViz's fixed frame: target_frame when set, else base_link (a robot's); a camera without tf: its frame -->
  <arg name="rviz_fixed_frame" default="$(eval target_frame if target_frame != '' else 'base_link')"/>
  <arg name="tf_timeout" default="0.3"/>  <!-- wall seconds to wait for a transform -->
  <arg name="tf_cache_time" default="30.0"/>  <!-- seconds of tf history the gate keeps -->
  <arg name="viewpoint_frame" default=""/>  <!-- normals face this frame's origin (tf2 at the stamp); "" = the
                                               cloud's sensor origin (its frame's origin over the wire) -->
  <arg name="up_x" default="0.0"/>        <!-- the table's up axis in target_frame -->
  <arg name="up_y" default="0.0"/>
  <arg name="up_z" default="1.0"/>
  <!-- Worker threads of the manager this file starts: stages of consecutive frames can overlap, and a
       stage waiting for tf2 (target_frame, viewpoint_frame) does not hold up the rest. -->
  <arg name="manager_threads" default="4"/>

  <param if="$(arg use_sim_time)" name="/use_sim_time" value="true"/>

  <group ns="$(arg ns)">
    <arg name="manager_name" value="$(eval '/' + ns + '/manager' if manager == '' else ('' if manager.startswith('/') else '/') + manager)"/>
    <!-- tabletop_manager: `nodelet manager` that unloads its nodelets (and their bonds) before it ends
         (src/nodelets/manager_main.cpp: nodelet's own crashed at shutdown when a bond was left) -->
    <node if="$(eval manager == '')" pkg="tabletop_segmentation" type="tabletop_manager" name="manager" output="screen">
      <param name="num_worker_threads" value="$(arg manager_threads)"/>
      <!-- glibc returns every buffer over 128 KiB to the kernel on free, so each 640x480 frame's
           buffers would be faulted in again every frame; keeping them mapped costs address space, not
           CPU (the nodelets' ~keep_buffers_mapped does the same from inside; doc/nodelets.md). -->
      <env name="MALLOC_MMAP_THRESHOLD_" value="536870912"/>
      <env name="MALLOC_TRIM_THRESHOLD_" value="536870912"/>
      <env name="MALLOC_TOP_PAD_" value="67108864"/>
      <env name="MALLOC_ARENA_MAX" value="1"/>  <!-- one heap: what a give-back frees is all returned -->
    </node>

    <group unless="$(arg composite)">
      <rosparam command="load" file="$(arg config)"/>
      <node if="$(eval target_frame != '')" pkg="nodelet" type="nodelet" name="transformer" output="screen"
            args="load tabletop_segmentation/CloudTransformer $(arg manager_name) $(arg bond_flag)">
        <param name="target_frame" value="$(arg target_frame)"/>
        <param name="tf_timeout" value="$(arg tf_timeout)"/>
        <param name="tf_cache_time" value="$(arg tf_cache_time)"/>
        <param name="point_type" value="$(arg point_type)"/>
        <param name="lazy" value="$(arg lazy)"/>
        <remap from="~input" to="$(arg input)"/>
      </node>
      <group if="$(eval target_frame != '')">
        <param name="plane/axis_mode" value="fixed"/>
        <param name="plane/axis_x" value="$(arg up_x)"/>
        <param name="plane/axis_y" value="$(arg up_y)"/>
        <param name="plane/axis_z" value="$(arg up_z)"/>
      </group>
      <group if="$(eval viewpoint_frame != '')">
        <param name="normals/viewpoint_frame" value="$(arg viewpoint_frame)"/>
        <param name="normals/tf_timeout" value="$(arg tf_timeout)"/>
        <param name="normals/tf_cache_time" value="$(arg tf_cache_time)"/>
      </group>
      <!-- The chain: one Step nodelet per step of the list, loaded and wired in order by the loader. -->
      <rosparam if="$(eval pipeline != '')" command="load" file="$(arg pipeline)"/>
      <node pkg="tabletop_segmentation" type="tabletop_pipeline_loader" name="loader" output="screen">
        <param name="manager" value="$(arg manager_name)"/>
        <param name="input" value="$(eval input if target_frame == '' else 'transformer/output')"/>
        <param name="bond" value="$(arg bond)"/>
        <param name="input_queue_size" value="$(arg input_queue_size)"/>
        <rosparam param="step_params" subst_value="true">{lazy: $(arg lazy), debug_addresses: $(arg debug_addresses), point_type: $(arg point_type)}</rosparam>
      </node>
    </group>

    <group if="$(arg composite)">
      <rosparam command="load" file="$(arg config)" ns="segmentation"/>
      <rosparam if="$(eval pipeline != '')" command="load" file="$(arg pipeline)" ns="segmentation"/>
      <group if="$(eval target_frame != '' or viewpoint_frame != '')">
        <param name="segmentation/tf_timeout" value="$(arg tf_timeout)"/>
        <param name="segmentation/tf_cache_time" value="$(arg tf_cache_time)"/>
      </group>
      <param name="segmentation/queue_size" value="$(arg input_queue_size)"/>
      <param if="$(eval viewpoint_frame != '')" name="segmentation/viewpoint_frame" value="$(arg viewpoint_frame)"/>
      <group if="$(eval target_frame != '')">
        <param name="segmentation/target_frame" value="$(arg target_frame)"/>
        <param name="segmentation/plane/axis_mode" value="fixed"/>
        <param name="segmentation/plane/axis_x" value="$(arg up_x)"/>
        <param name="segmentation/plane/axis_y" value="$(arg up_y)"/>
        <param name="segmentation/plane/axis_z" value="$(arg up_z)"/>
      </group>
      <include file="$(find tabletop_segmentation)/launch/stage_segmentation.launch">
        <arg name="manager" value="$(arg manager_name)"/>
        <arg name="bond" value="$(arg bond)"/>
        <arg name="input" value="$(arg input)"/>
        <arg name="point_type" value="$(arg point_type)"/>
        <arg name="lazy" value="$(arg lazy)"/>
        <arg name="debug_addresses" value="$(arg debug_addresses)"/>
      </include>
    </group>

    <!-- The .rviz topics are relative to this namespace; the composite's intermediates live under segmentation/. -->
    <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz"
          args="-d $(find tabletop_segmentation)/rviz/tabletop.rviz -f $(arg rviz_fixed_frame)">
      <remap if="$(arg composite)" from="voxel_grid/output" to="segmentation/voxel_grid/output"/>
      <remap if="$(arg composite)" from="plane/output" to="segmentation/plane/output"/>
      <remap if="$(arg composite)" from="hull/polygon" to="segmentation/hull/polygon"/>
    </node>
  </group>
</launch>
