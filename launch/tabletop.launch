<!-- Tabletop segmentation: a chain of nodelets (or the composite nodelet) in one manager.
     Outputs, under /$(arg ns): objects (tabletop_segmentation/ObjectArray), biggest, labels,
     centroids, biggest_centroid, markers; every stage's intermediates under /$(arg ns)/<stage>/.
     Parameters: $(arg config), one section per stage. -->
<launch>
  <arg name="input" default="/camera/depth_registered/points"/>  <!-- PointCloud2 -->
  <arg name="manager" default=""/>        <!-- empty: start a manager /$(arg ns)/manager; else the name of a running one to join -->
  <arg name="config" default="$(find tabletop_segmentation)/config/tabletop.yaml"/>
  <arg name="composite" default="false"/> <!-- true: one TabletopSegmentation nodelet instead of the chain -->
  <arg name="rviz" default="false"/>
  <arg name="ns" default="tabletop"/>
  <arg name="point_type" default="auto"/> <!-- auto | xyz | xyzrgb | xyzi -->
  <arg name="lazy" default="true"/>
  <arg name="approximate_sync" default="false"/>
  <arg name="debug_addresses" default="false"/>
  <arg name="manager_threads" default="4"/>

  <group ns="$(arg ns)">
    <arg name="manager_name" value="$(eval '/' + ns + '/manager' if manager == '' else manager)"/>
    <node if="$(eval manager == '')" pkg="nodelet" type="nodelet" name="manager" args="manager" output="screen">
      <param name="num_worker_threads" value="$(arg manager_threads)"/>
      <!-- glibc returns every buffer over 128 KiB to the kernel on free, so each 640x480 frame's
           buffers are paged in again (measured, bench/: 75 % of the chain's CPU). Keeping them mapped
           costs ~100 MB of address space and makes the chain 4x cheaper than pcl_ros's. -->
      <env name="MALLOC_MMAP_THRESHOLD_" value="536870912"/>
      <env name="MALLOC_TRIM_THRESHOLD_" value="536870912"/>
      <env name="MALLOC_TOP_PAD_" value="67108864"/>
    </node>

    <group unless="$(arg composite)">
      <rosparam command="load" file="$(arg config)"/>
      <include file="$(find tabletop_segmentation)/launch/stage_voxel_grid.launch">
        <arg name="manager" value="$(arg manager_name)"/>
        <arg name="input" value="$(arg input)"/>
        <arg name="point_type" value="$(arg point_type)"/>
        <arg name="lazy" value="$(arg lazy)"/>
        <arg name="debug_addresses" value="$(arg debug_addresses)"/>
      </include>
      <include file="$(find tabletop_segmentation)/launch/stage_crop.launch">
        <arg name="manager" value="$(arg manager_name)"/>
        <arg name="input" value="voxel_grid/output"/>
        <arg name="lazy" value="$(arg lazy)"/>
        <arg name="debug_addresses" value="$(arg debug_addresses)"/>
      </include>
      <include file="$(find tabletop_segmentation)/launch/stage_normals.launch">
        <arg name="manager" value="$(arg manager_name)"/>
        <arg name="input" value="crop/output"/>
        <arg name="lazy" value="$(arg lazy)"/>
        <arg name="debug_addresses" value="$(arg debug_addresses)"/>
      </include>
      <include file="$(find tabletop_segmentation)/launch/stage_plane.launch">
        <arg name="manager" value="$(arg manager_name)"/>
        <arg name="input" value="normals/output"/>
        <arg name="lazy" value="$(arg lazy)"/>
        <arg name="debug_addresses" value="$(arg debug_addresses)"/>
      </include>
      <include file="$(find tabletop_segmentation)/launch/stage_hull.launch">
        <arg name="manager" value="$(arg manager_name)"/>
        <arg name="input" value="plane/output"/>
        <arg name="plane" value="plane/table"/>
        <arg name="lazy" value="$(arg lazy)"/>
        <arg name="approximate_sync" value="$(arg approximate_sync)"/>
        <arg name="debug_addresses" value="$(arg debug_addresses)"/>
      </include>
      <include file="$(find tabletop_segmentation)/launch/stage_prism.launch">
        <arg name="manager" value="$(arg manager_name)"/>
        <arg name="input" value="normals/output"/>
        <arg name="table" value="hull/table"/>
        <arg name="lazy" value="$(arg lazy)"/>
        <arg name="approximate_sync" value="$(arg approximate_sync)"/>
        <arg name="debug_addresses" value="$(arg debug_addresses)"/>
      </include>
      <include file="$(find tabletop_segmentation)/launch/stage_clusters.launch">
        <arg name="manager" value="$(arg manager_name)"/>
        <arg name="input" value="prism/output"/>
        <arg name="table" value="hull/table"/>
        <arg name="full_resolution" value="voxel_grid/full_resolution"/>
        <arg name="lazy" value="$(arg lazy)"/>
        <arg name="approximate_sync" value="$(arg approximate_sync)"/>
        <arg name="debug_addresses" value="$(arg debug_addresses)"/>
      </include>
    </group>

    <group if="$(arg composite)">
      <rosparam command="load" file="$(arg config)" ns="segmentation"/>
      <include file="$(find tabletop_segmentation)/launch/stage_segmentation.launch">
        <arg name="manager" value="$(arg manager_name)"/>
        <arg name="input" value="$(arg input)"/>
        <arg name="point_type" value="$(arg point_type)"/>
        <arg name="lazy" value="$(arg lazy)"/>
        <arg name="debug_addresses" value="$(arg debug_addresses)"/>
      </include>
    </group>

    <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find tabletop_segmentation)/rviz/tabletop.rviz"/>
  </group>
</launch>
