# The default list with a statistical outlier removal after the crop (sparse sensor noise, flying
# pixels at depth edges).
pipeline:
  - voxel_grid: {leaf_x: 0.01, leaf_y: 0.01, leaf_z: 0.01}
  - crop: {max_z: 2.5}
  - outlier_removal: {method: statistical, mean_k: 16, stddev: 1.5}
  - normals: {radius: 0.02}
  - table_plane: {}
  - table_hull: {scale: 0.98}
  - prism: {height_min: 0.01, height_max: 0.6}
  - clusters: {tolerance: 0.02}
