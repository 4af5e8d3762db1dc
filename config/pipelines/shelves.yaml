# The default list with up to three horizontal surfaces (a table, a side table, a shelf board, a
# box lid with something on it): each with its hull, prism and objects; every object says which
# surface it stands on (ObjectArray.surfaces, Object.surface; markers surface_1, surface_2).
pipeline:
  - voxel_grid: {leaf_x: 0.01, leaf_y: 0.01, leaf_z: 0.01}
  - crop: {}
  - normals: {radius: 0.02}
  - plane: {max_surfaces: 3}
  - hull: {}
  - prism: {height_min: 0.01, height_max: 0.6}
  - clusters: {tolerance: 0.02}
