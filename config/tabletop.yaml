# Parameters of every stage, with the core's defaults (tabletop::parameterTable()).
# Sections = stage names (PipelineParams::visitStages) = the stage nodelets' names in
# launch/tabletop.launch and the composite's sub-namespaces. test_param_consistency checks that
# this file, cfg/*.cfg and the core agree. Units: meters, degrees, points.
voxel_grid:
  enabled: true
  leaf_x: 0.01                 # m
  leaf_y: 0.01                 # m
  leaf_z: 0.01                 # m
  min_points_per_voxel: 1      # points
  num_threads: 0               # 0 = all cores; the same voxels (1: one thread, a little less CPU at 30 Hz)
crop:
  enabled: true
  min_x: -5.0                  # m
  max_x: 5.0
  min_y: -5.0
  max_y: 5.0
  min_z: -5.0
  max_z: 5.0
  negative: false
  keep_organized: false
normals:
  method: grid                 # grid | radius | knn
  radius: 0.02                 # m
  k: 16                        # points
  num_threads: 0               # 0 = all cores; results do not depend on it
  use_full_resolution_surface: false
plane:
  axis_mode: auto              # auto | fixed
  axis_x: 0.0
  axis_y: -1.0
  axis_z: 0.0
  auto_axis_max_angle_deg: 60.0
  angle_tolerance_deg: 10.0
  distance_threshold: 0.01     # m
  normal_distance_weight: 0.1
  max_iterations: 200
  probability: 0.99
  seed: 0
  min_inliers: 300             # points
  max_surfaces: 1              # >1: also other horizontal surfaces with objects on them (shelves)
hull:
  scale: 1.0
  padding: 0.0                 # m
prism:
  height_min: 0.01             # m above the table
  height_max: 0.6              # m above the table
clusters:
  tolerance: 0.02              # m
  min_cluster_size: 30         # points (downsampled)
  max_cluster_size: 1000000
  refine: true
  concave_angle_deg: 25.0       # deg
  fold_angle_deg: 120.0         # deg
  boundary_radius: 0.02         # m
  min_segment_size: 30
