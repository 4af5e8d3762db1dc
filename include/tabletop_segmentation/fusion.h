/**
 * \file fusion.h
 * \brief ViewFusion: voxel-merged accumulation of several views of a scene that are already in one
 * (fixed) frame, so that a table seen from several sides can be segmented as one cloud.
 *
 * Every view is reduced to one sum per voxel (cubic cells of edge leaf_size) when it is added; the
 * fused cloud has one point per occupied voxel, the mean of every point of every kept view that fell
 * into it (position, and color / intensity when the point type has them). Adding the same view
 * again therefore does not add points: the density of the fused cloud stays that of one voxel grid,
 * however many views overlap.
 *
 * max_views > 0 keeps the last max_views views (a sliding window); 0 keeps every view since the
 * last reset(). ROS-free: PCL common only. All lengths are meters.
 */
#pragma once

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <cstddef>
#include <cstdint>
#include <deque>
#include <string>
#include <vector>

namespace tabletop
{

/// \brief Parameters of ViewFusion.
struct FusionParams
{
  double leaf_size = 0.005;  ///< meters, voxel edge of the merge grid (0.0005 .. 1)
  int max_views = 0;         ///< views kept: the last max_views (1 .. 10000), 0 = all since reset()
};

/// \brief "" when the parameters are valid, else which one is wrong and why.
std::string checkFusionParams(const FusionParams& params);

/// \brief Voxel-merged accumulation of views in one frame (see the file comment).
/// PointT: pcl::PointXYZ, pcl::PointXYZRGB or pcl::PointXYZI (explicitly instantiated).
template <typename PointT>
class ViewFusion
{
public:
  /// \throws std::invalid_argument for invalid parameters (checkFusionParams()).
  explicit ViewFusion(const FusionParams& params = FusionParams());

  /// \brief Replaces the parameters; a new leaf size or a smaller window drops the kept views.
  /// \throws std::invalid_argument for invalid parameters (the old ones stay).
  void setParams(const FusionParams& params);
  const FusionParams& params() const { return params_; }

  /// \brief Adds one view (already in the fusion frame). Points with a non-finite coordinate, or
  /// more than 2^20 leaf sizes from the origin along an axis, are skipped. An empty view still counts
  /// as a view (it pushes the oldest one out of the window). Returns the number of points used.
  std::size_t addView(const pcl::PointCloud<PointT>& view);

  /// \brief Forgets every view.
  void reset();

  /// \brief Number of views kept (<= max_views when max_views > 0).
  std::size_t viewCount() const;

  /// \brief Total number of points used by the kept views.
  std::size_t pointCount() const;

  /// \brief The fused cloud: one point per occupied voxel (mean of its points), unorganized,
  /// is_dense, in voxel key order (deterministic). Empty when no view holds a point.
  void fused(pcl::PointCloud<PointT>& out) const;

  /// \brief One voxel's sums (exposed for the unit tests' expectations; not needed to use the class).
  struct VoxelSum
  {
    uint64_t key = 0;
    double x = 0, y = 0, z = 0;
    double r = 0, g = 0, b = 0, intensity = 0;
    uint32_t count = 0;
  };

private:
  FusionParams params_;
  std::deque<std::vector<VoxelSum>> views_;  ///< sliding window (max_views > 0), sorted by key
  std::vector<VoxelSum> all_;                ///< running merge (max_views == 0), sorted by key
  std::size_t all_views_ = 0;
  std::size_t points_ = 0;
  std::deque<std::size_t> view_points_;
};

}  // namespace tabletop
