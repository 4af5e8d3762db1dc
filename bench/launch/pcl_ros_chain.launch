<!-- Benchmark only: pcl_ros's classic tabletop chain in one EXISTING manager, with the parameters
     of our core's defaults (tabletop::PipelineParams). Needs bench/pcl_ros_pkg first on
     ROS_PACKAGE_PATH (bench/run does it) so that pluginlib finds Debian's libpcl_ros_* libraries.
     Input: $(arg input) (PointCloud2). Result: /bench_pcl/clusters/output, one PointCloud2 per
     cluster, the i-th stamped input stamp + i ms. The table axis for SACSegmentationFromNormals
     comes on /bench_pcl/plane/axis (pcl_msgs/ModelCoefficients), published by the driver. -->
<launch>
  <arg name="manager"/>
  <arg name="input" default="/bench/input"/>
  <arg name="leaf" default="0.01"/>
  <arg name="normal_radius" default="0.02"/>  <!-- NormalParams::radius -->
  <arg name="eps_angle" default="0.174533"/>  <!-- 10 deg, PlaneParams::angle_tolerance_deg -->
  <!-- Queues (pcl_ros's max_queue_size, default 3, is both the subscriber queue and the synchronizer's):
       single-input nodelets keep only the newest cloud (latest wins, as ours); the synchronized ones keep
       10 so that the fast branch (passthrough/output) still holds the stamp the slow branch (normals, hull,
       prism) delivers late. With 3 everywhere, fed at 30 Hz, the synchronizers matched almost nothing
       (5-16 of 150 frames answered, bench 2026-12-15). -->
  <arg name="queue" default="1"/>
  <arg name="sync_queue" default="10"/>

  <group ns="bench_pcl">
    <node pkg="nodelet" type="nodelet" name="voxel" args="load pcl_bench/VoxelGrid $(arg manager)">
      <param name="max_queue_size" value="$(arg queue)"/>
      <remap from="~input" to="$(arg input)"/>
      <rosparam subst_value="true">
        leaf_size: $(arg leaf)
        filter_field_name: ""
        min_points_per_voxel: 1
      </rosparam>
    </node>
    <node pkg="nodelet" type="nodelet" name="passthrough" args="load pcl_bench/PassThrough $(arg manager)">
      <param name="max_queue_size" value="$(arg queue)"/>
      <remap from="~input" to="voxel/output"/>
      <rosparam>
        filter_field_name: z
        filter_limit_min: -5.0
        filter_limit_max: 5.0
      </rosparam>
    </node>
    <node pkg="nodelet" type="nodelet" name="normals" args="load pcl_bench/NormalEstimationOMP $(arg manager)">
      <param name="max_queue_size" value="$(arg queue)"/>
      <remap from="~input" to="passthrough/output"/>
      <rosparam subst_value="true">
        k_search: 0
        radius_search: $(arg normal_radius)
        spatial_locator: 0
      </rosparam>
    </node>
    <node pkg="nodelet" type="nodelet" name="plane" args="load pcl_bench/SACSegmentationFromNormals $(arg manager)">
      <param name="max_queue_size" value="$(arg sync_queue)"/>
      <remap from="~input" to="passthrough/output"/>
      <remap from="~normals" to="normals/output"/>
      <rosparam subst_value="true">
        model_type: 16              # SACMODEL_NORMAL_PARALLEL_PLANE
        method_type: 0              # RANSAC
        distance_threshold: 0.01
        normal_distance_weight: 0.1
        eps_angle: $(arg eps_angle)
        max_iterations: 200
        probability: 0.99
        optimize_coefficients: true
        min_inliers: 300
        axis: [0.0, -1.0, 0.0]      # replaced per scene on ~axis
      </rosparam>
    </node>
    <!-- pcl_ros 1.7.5's ProjectInliers always synchronizes input + indices + model (its use_indices is a
         TODO), so it takes the plane inliers directly; an ExtractIndices of the table before it would
         have no consumer (a lazy nodelet without subscribers does no work), so there is none. -->
    <node pkg="nodelet" type="nodelet" name="project" args="load pcl_bench/ProjectInliers $(arg manager)">
      <param name="max_queue_size" value="$(arg sync_queue)"/>
      <remap from="~input" to="passthrough/output"/>
      <remap from="~indices" to="plane/inliers"/>
      <remap from="~model" to="plane/model"/>
      <rosparam>
        model_type: 0               # SACMODEL_PLANE
        copy_all_data: false
      </rosparam>
    </node>
    <node pkg="nodelet" type="nodelet" name="hull" args="load pcl_bench/ConvexHull2D $(arg manager)">
      <param name="max_queue_size" value="$(arg queue)"/>
      <remap from="~input" to="project/output"/>
    </node>
    <node pkg="nodelet" type="nodelet" name="prism" args="load pcl_bench/ExtractPolygonalPrismData $(arg manager)">
      <param name="max_queue_size" value="$(arg sync_queue)"/>
      <remap from="~input" to="passthrough/output"/>
      <remap from="~planar_hull" to="hull/output"/>
      <rosparam>
        height_min: 0.01
        height_max: 0.6
      </rosparam>
    </node>
    <node pkg="nodelet" type="nodelet" name="objects" args="load pcl_bench/ExtractIndices $(arg manager)">
      <param name="max_queue_size" value="$(arg sync_queue)"/>
      <remap from="~input" to="passthrough/output"/>
      <remap from="~indices" to="prism/output"/>
      <rosparam>
        negative: false
      </rosparam>
    </node>
    <node pkg="nodelet" type="nodelet" name="clusters" args="load pcl_bench/EuclideanClusterExtraction $(arg manager)">
      <param name="max_queue_size" value="$(arg queue)"/>
      <remap from="~input" to="objects/output"/>
      <rosparam>
        cluster_tolerance: 0.02
        spatial_locator: 0
        cluster_min_size: 30
        cluster_max_size: 1000000
      </rosparam>
    </node>
  </group>
</launch>
