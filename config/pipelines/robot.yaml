# The default list with what a grasping stack takes directly: a box or cylinder per object and the
# table as a box (primitives), ids that stay from frame to frame (track), a triangle mesh per
# object (mesh). The three come after clusters; each can be left out on its own.
pipeline:
  - voxel_grid: {leaf_x: 0.01, leaf_y: 0.01, leaf_z: 0.01}
  - crop: {}
  - normals: {radius: 0.02}
  - plane: {}
  - hull: {}
  - prism: {height_min: 0.01, height_max: 0.6}
  - clusters: {tolerance: 0.02}
  - primitives: {table_thickness: 0.02}
  - track: {max_distance: 0.05, hold_frames: 15}
  - mesh: {max_edge: 0.02}
