#include <tabletop_segmentation/table_search.h>

#include <algorithm>

#include "point_access.h"

namespace tabletop
{

template <typename PointNT>
TablePlane findTablePlane(const pcl::PointCloud<PointNT>& cloud, const PipelineParams& params)
{
  const std::size_t min_objects = static_cast<std::size_t>(std::max(1, params.clusters.min_cluster_size));
  TablePlane first = segmentTablePlane(cloud, params.plane);
  if (!first.found) return first;
  // The usual frame: something stands on the largest plane, and too little lies below it for
  // another table there. Then no other plane is searched (that search is most of the cost).
  {
    const TableHull hull = computeTableHull(cloud, first.inliers, first, params.hull);
    const std::size_t on_it = hull.valid() ? extractPrism(cloud, first, hull, params.prism).size() : 0;
    const float below = -2.f * static_cast<float>(params.plane.distance_threshold);
    std::size_t under = 0;
    for (const auto& p : cloud) under += first.height(Eigen::Vector3f(p.x, p.y, p.z)) < below;  // NaN compares false
    if (on_it >= min_objects && under < static_cast<std::size_t>(params.plane.min_inliers)) return first;
  }

  std::vector<TablePlane> planes = segmentTablePlanes(cloud, params.plane, kTableCandidates);
  if (planes.size() == 1 || !planes.front().found) return std::move(planes.front());

  // Prism of every candidate (a few hundred microseconds each; the pipeline recomputes the chosen one's).
  std::vector<std::vector<int>> above(planes.size());
  for (std::size_t k = 0; k < planes.size(); ++k)
  {
    const TableHull hull = computeTableHull(cloud, planes[k].inliers, planes[k], params.hull);
    if (hull.valid())
    {
      above[k] = extractPrism(cloud, planes[k], hull, params.prism);
      std::sort(above[k].begin(), above[k].end());
    }
  }
  // A plane most of whose inliers stand in another plane's prism is an object's top (a box lid,
  // however large), not the table under it. (Heights are above 0 in the prism, so two planes cannot
  // both be on top of each other.)
  auto isObjectTop = [&](std::size_t k)
  {
    for (std::size_t d = 0; d < planes.size(); ++d)
    {
      if (d == k || above[d].empty()) continue;
      std::size_t in = 0;
      for (int i : planes[k].inliers) in += std::binary_search(above[d].begin(), above[d].end(), i);
      if (in * 5 >= planes[k].inliers.size() * 4) return true;
    }
    return false;
  };
  for (std::size_t k = 0; k < planes.size(); ++k)
    if (above[k].size() >= min_objects && !isObjectTop(k)) return std::move(planes[k]);
  return std::move(planes.front());
}

#define TABLETOP_INSTANTIATE(T) template TablePlane findTablePlane<T>(const pcl::PointCloud<T>&, const PipelineParams&);
TABLETOP_FOR_NORMAL_TYPES(TABLETOP_INSTANTIATE)
#undef TABLETOP_INSTANTIATE

}  // namespace tabletop
