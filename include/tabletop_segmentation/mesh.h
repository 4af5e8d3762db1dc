/**
 * \file mesh.h
 * \brief Per-object triangle meshes from the full-resolution points: a mesh of the pixel grid for
 * organized clouds (each 2x2 block of object pixels gives two triangles, cut at depth
 * discontinuities), PCL's greedy projection triangulation otherwise. ROS-free.
 */
#pragma once

#include <tabletop_segmentation/stages.h>

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

namespace tabletop
{

/// \brief Vertices (cloud frame, meters) and triangles (indices into vertices). The triangles of
/// an organized mesh face the sensor (counter-clockwise seen from it).
struct TriangleMesh
{
  std::vector<Eigen::Vector3f> vertices;
  std::vector<std::array<uint32_t, 3>> triangles;
  bool empty() const { return triangles.empty(); }
};

/// \brief Parameters of the object meshes.
struct MeshParams
{
  /// meters; organized: a triangle with a longer edge spans a depth discontinuity and is left out
  float max_edge = 0.02f;
  /// pixels between the grid vertices of an organized mesh (1 = every pixel; 2 = a quarter of them)
  int pixel_step = 1;
  /// meters; unorganized: neighbourhood of the normals and longest edge of the reconstruction
  float search_radius = 0.025f;
  /// unorganized: at most this many of the object's points go into the reconstruction (evenly strided)
  int max_points = 20000;
};

/// \brief The mesh of one object's points (indices into input). Organized input (height > 1):
/// the pixel grid mesh; otherwise the greedy projection triangulation. Empty for fewer than 3 points.
template <typename PointT>
TriangleMesh objectMesh(const pcl::PointCloud<PointT>& input, const std::vector<int>& indices,
                        const MeshParams& params = MeshParams());

/// \brief objectMesh() of every object, in order (one shared pixel map for organized input).
template <typename PointT>
std::vector<TriangleMesh> objectMeshes(const pcl::PointCloud<PointT>& input, const std::vector<ObjectInfo>& objects,
                                       const MeshParams& params = MeshParams());

}  // namespace tabletop
