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
