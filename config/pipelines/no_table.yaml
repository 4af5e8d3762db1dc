# No table: clusters of everything left after the filters (a shelf seen from the front, an object
# held in a hand). Without a normals step the clusters are not refined (touching objects stay one).
pipeline:
  - voxel_grid: {leaf_x: 0.01, leaf_y: 0.01, leaf_z: 0.01}
  - crop: {min_z: 0.2, max_z: 2.0}
  - clusters: {tolerance: 0.02, min_cluster_size: 30}
