# The default list: what tabletop.launch, the composite and the CLI run when no list is given.
# Parameters left out take the core's defaults (config/tabletop.yaml lists them).
pipeline:
  - voxel_grid: {leaf_x: 0.01, leaf_y: 0.01, leaf_z: 0.01}
  - crop: {}
  - normals: {radius: 0.02}
  - plane: {}
  - hull: {}
  - prism: {height_min: 0.01, height_max: 0.6}
  - clusters: {tolerance: 0.02}
