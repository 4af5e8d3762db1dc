// Several horizontal surfaces (surfaces.h).
#include <tabletop_segmentation/surfaces.h>
#include <tabletop_segmentation/table_search.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "point_access.h"

namespace tabletop
{
namespace
{

/// Height of the centroid of b's inliers above a: two searches can return one physical surface
/// twice (the second from the inliers the first left at its noisy edge).
template <typename PointNT>
bool sameSurface(const pcl::PointCloud<PointNT>& cloud, const TablePlane& a, const TablePlane& b, float tolerance)
{
  if (b.inliers.empty()) return true;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (int i : b.inliers) c += Eigen::Vector3d(cloud[i].x, cloud[i].y, cloud[i].z);
  c /= static_cast<double>(b.inliers.size());
  return std::fabs(a.height(c.cast<float>())) < tolerance;
}

}  // namespace

template <typename PointNT>
std::vector<TablePlane> findSurfaces(const pcl::PointCloud<PointNT>& cloud, const PipelineParams& params)
{
  std::vector<TablePlane> out;
  out.push_back(findTablePlane(cloud, params));
  const std::size_t max_surfaces = static_cast<std::size_t>(std::max(1, params.plane.max_surfaces));
  if (max_surfaces == 1 || !out.front().found) return out;

  const std::size_t min_objects = static_cast<std::size_t>(std::max(1, params.clusters.min_cluster_size));
  const float same = 3.f * static_cast<float>(params.plane.distance_threshold);
  // A few more candidates than surfaces: some are object tops with nothing on them.
  std::vector<TablePlane> planes =
      segmentTablePlanes(cloud, params.plane, static_cast<int>(max_surfaces) + kTableCandidates - 1);
  for (TablePlane& candidate : planes)
  {
    if (out.size() >= max_surfaces) break;
    if (!candidate.found) continue;
    bool taken = false;
    for (const TablePlane& s : out) taken = taken || sameSurface(cloud, s, candidate, same);
    if (taken) continue;
    const TableHull hull = computeTableHull(cloud, candidate.inliers, candidate, params.hull);
    if (!hull.valid() || extractPrism(cloud, candidate, hull, params.prism).size() < min_objects) continue;
    out.push_back(std::move(candidate));
  }
  return out;
}

template <typename PointT>
std::vector<std::vector<int>> surfacePrisms(const pcl::PointCloud<PointT>& cloud,
                                            const std::vector<const TablePlane*>& planes,
                                            const std::vector<const TableHull*>& hulls, const PrismParams& params)
{
  const std::size_t n = planes.size();
  std::vector<std::vector<int>> out(n);
  if (hulls.size() != n || n == 0) return out;
  constexpr int kNone = -1;
  std::vector<int> owner(cloud.size(), kNone);
  std::vector<float> lowest(cloud.size(), std::numeric_limits<float>::infinity());
  for (std::size_t s = 0; s < n; ++s)
    for (int i : extractPrism(cloud, *planes[s], *hulls[s], params))
    {
      const float h = planes[s]->height(Eigen::Vector3f(cloud[i].x, cloud[i].y, cloud[i].z));
      if (h < lowest[i]) lowest[i] = h, owner[i] = static_cast<int>(s);
    }
  for (std::size_t i = 0; i < owner.size(); ++i)
    if (owner[i] >= 0) out[static_cast<std::size_t>(owner[i])].push_back(static_cast<int>(i));
  return out;
}

#define TABLETOP_INSTANTIATE(T) \
  template std::vector<TablePlane> findSurfaces<T>(const pcl::PointCloud<T>&, const PipelineParams&);
TABLETOP_FOR_NORMAL_TYPES(TABLETOP_INSTANTIATE)
#undef TABLETOP_INSTANTIATE
#define TABLETOP_INSTANTIATE(T)                                                                  \
  template std::vector<std::vector<int>> surfacePrisms<T>(const pcl::PointCloud<T>&,             \
                                                          const std::vector<const TablePlane*>&, \
                                                          const std::vector<const TableHull*>&, const PrismParams&);
TABLETOP_FOR_ALL_TYPES(TABLETOP_INSTANTIATE)
#undef TABLETOP_INSTANTIATE

}  // namespace tabletop
