/**
 * \file stages.h
 * \brief The core's stages: ROS-free functions over pcl::PointCloud<T>.
 *
 * Each is instantiated for pcl::PointXYZ, PointXYZRGB, PointXYZI (input stages) and for
 * PointNormal, PointXYZRGBNormal, PointXYZINormal (stages that need normals). Invalid
 * parameters throw tabletop::InvalidParameter; empty, all-NaN or degenerate inputs give an
 * empty result (never a throw, never a crash). Units are meters unless said otherwise.
 */
#pragma once

#include <pcl/point_cloud.h>
#include <tabletop_segmentation/params.h>
#include <tabletop_segmentation/point_types.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

namespace tabletop
{

/// \brief Output of the voxel grid.
template <typename PointT>
struct VoxelGridResult
{
  pcl::PointCloud<PointT> cloud;    ///< one point per kept voxel: centroid, mean color / intensity
  std::vector<int> point_to_voxel;  ///< per input point: index into cloud, or -1 (invalid / dropped)
  std::size_t invalid_points = 0;   ///< NaN / inf / out-of-grid-range input points
};

/// \brief Averages the points of each voxel. Output is unorganized (height 1) and keeps the
/// input's header and sensor origin. Also returns, per input point, the voxel it went into.
template <typename PointT>
void voxelGrid(const pcl::PointCloud<PointT>& input, const VoxelGridParams& params, VoxelGridResult<PointT>& out);

/// \brief Indices of the points inside (negative: outside) the box; NaN points never pass.
template <typename PointT>
std::vector<int> cropBoxIndices(const pcl::PointCloud<PointT>& input, const CropParams& params);

/// \brief Crop box as a cloud: the kept points, or with keep_organized the input's layout with
/// removed points set to NaN. Keeps the header.
template <typename PointT>
void cropBox(const pcl::PointCloud<PointT>& input, const CropParams& params, pcl::PointCloud<PointT>& out);

/// \brief Indices of the points kept by the outlier test (see OutlierRemovalParams), in order; points
/// with a non-finite coordinate never pass. Work is bounded by mean_k (statistical) or
/// min_neighbors (radius) neighbours per point.
template <typename PointT>
std::vector<int> outlierRemovalIndices(const pcl::PointCloud<PointT>& input, const OutlierRemovalParams& params);

/// \brief Indices of the points whose `params.field` lies in [min, max] (outside with negative), in
/// order; points with a non-finite coordinate or field never pass. Returns false, with `why`, when
/// the point type has no such field.
template <typename PointT>
bool passthroughIndices(const pcl::PointCloud<PointT>& input, const PassthroughParams& params, std::vector<int>& out,
                        std::string& why);

/// \brief Normals (and curvature) for every point of input, oriented towards the viewpoint
/// (input.sensor_origin_). Points without enough neighbours get NaN normals. If surface is
/// non-null (and params.use_full_resolution_surface) neighbours are searched among its points.
template <typename PointT>
void estimateNormals(const pcl::PointCloud<PointT>& input, const NormalParams& params,
                     pcl::PointCloud<typename WithNormal<PointT>::type>& out,
                     const pcl::PointCloud<PointT>* surface = nullptr);

/// \brief The table plane found by RANSAC.
struct TablePlane
{
  bool found = false;
  Eigen::Vector4f coefficients =
      Eigen::Vector4f::Zero();                          ///< a b c d, unit normal pointing up (towards the sensor side)
  Eigen::Vector3f axis_used = Eigen::Vector3f::Zero();  ///< the axis the plane normal was checked against
  std::string axis_source;                              ///< "estimated", "fixed", or "prior (no estimate)"
  std::vector<int> inliers;                             ///< indices into the cloud given
  int iterations = 0;
  std::string reason;  ///< why no table, when !found

  /// signed height of p above the plane, meters
  float height(const Eigen::Vector3f& p) const { return coefficients.head<3>().dot(p) + coefficients[3]; }
};

/// \brief RANSAC for a plane whose normal is parallel to the (estimated or fixed) axis, with a
/// normal-weighted inlier distance as PCL's SACMODEL_NORMAL_PARALLEL_PLANE, then a least-squares
/// refit on the inliers. The densest heights (along the axis) of the points whose normals are
/// parallel to the axis are scored first, so random samples only improve on a deterministic start
/// and the table does not depend on the seed; the early stop's estimate is clamped to
/// max_iterations. Deterministic for a given params.seed.
template <typename PointNT>
TablePlane segmentTablePlane(const pcl::PointCloud<PointNT>& cloud, const PlaneParams& params);

/// \brief Up to max_planes planes parallel to the axis, largest first: each is searched as
/// segmentTablePlane does among the points the planes before it did not take. Every returned plane
/// is found, except a lone first entry that says why there is none.
template <typename PointNT>
std::vector<TablePlane> segmentTablePlanes(const pcl::PointCloud<PointNT>& cloud, const PlaneParams& params,
                                           int max_planes);

/// \brief The axis auto mode would use: dominant normal within auto_axis_max_angle_deg of the prior.
/// Returns false when there are too few valid normals.
template <typename PointNT>
bool estimateUpAxis(const pcl::PointCloud<PointNT>& cloud, const PlaneParams& params, Eigen::Vector3f& axis);

/// \brief Convex hull of the table in its plane, and the table's own frame.
struct TableHull
{
  std::vector<Eigen::Vector3f> vertices;                   ///< on the plane, counter-clockwise seen from above
  Eigen::Isometry3f pose = Eigen::Isometry3f::Identity();  ///< table frame in the cloud frame: origin hull centroid, z
                                                           ///< = plane normal, x = table's long side
  Eigen::Vector2f size = Eigen::Vector2f::Zero();          ///< extent along the table's x and y, meters
  bool valid() const { return vertices.size() >= 3; }
};

/// \brief Convex hull of the inliers projected onto the plane, scaled about its centroid by
/// params.scale, then offset outwards by params.padding. Fewer than 3 distinct points: invalid hull.
template <typename PointT>
TableHull computeTableHull(const pcl::PointCloud<PointT>& cloud, const std::vector<int>& inliers,
                           const TablePlane& plane, const HullParams& params);

/// \brief Recovers plane and hull from hull vertices alone (their order gives "up"); used by the
/// prism stage of the chain, which receives only the hull polygon. False if fewer than 3 vertices.
bool tableFromHullVertices(const std::vector<Eigen::Vector3f>& vertices, TablePlane& plane, TableHull& hull);

/// \brief Indices of the points whose height above the plane is in [height_min, height_max]
/// and whose projection lies inside the hull.
template <typename PointT>
std::vector<int> extractPrism(const pcl::PointCloud<PointT>& cloud, const TablePlane& plane, const TableHull& hull,
                              const PrismParams& params);

/// \brief Euclidean clusters among the given indices (empty indices = all points), largest first.
/// With params.refine, clusters are then split at concave creases (stacked / touching objects).
template <typename PointNT>
std::vector<std::vector<int>> clusterObjects(const pcl::PointCloud<PointNT>& cloud, const std::vector<int>& indices,
                                             const ClusterParams& params, const TablePlane* plane = nullptr);

/// \brief One object on the table.
struct ObjectInfo
{
  uint32_t label = 0;                                  ///< 1..N, also its value in the label image
  std::vector<int> indices;                            ///< into the full-resolution input
  std::size_t point_count = 0;                         ///< == indices.size()
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();  ///< mean of the points, cloud frame
  Eigen::Vector3f aabb_min = Eigen::Vector3f::Zero();  ///< axis-aligned box in the table frame (z up)
  Eigen::Vector3f aabb_max = Eigen::Vector3f::Zero();
  Eigen::Isometry3f box_pose =
      Eigen::Isometry3f::Identity();  ///< oriented box center/orientation, cloud frame; box z = table normal
  Eigen::Vector3f box_dimensions = Eigen::Vector3f::Zero();  ///< oriented box size along its x, y, z
  bool has_color = false;
  uint8_t r = 0, g = 0, b = 0;  ///< mean color
  bool has_intensity = false;
  float intensity = 0.f;  ///< mean intensity
  uint32_t surface = 0;   ///< the surface it stands on: 0 the table, k > 0 the k-th other (max_surfaces)
};

/// \brief Properties of each labelled object, computed from the full-resolution points.
/// labels has one entry per input point (0 = none, 1..N objects). Boxes are in the table frame,
/// their bottom extended to the table when the object reaches within 2 cm of it.
template <typename PointT>
std::vector<ObjectInfo> computeObjects(const pcl::PointCloud<PointT>& input, const std::vector<uint32_t>& labels,
                                       uint32_t num_labels, const TablePlane& plane, const TableHull& hull);

}  // namespace tabletop
