#include "refine.h"

#include "grid.h"
#include "point_access.h"

namespace tabletop
{
namespace detail
{

template <typename PointNT>
std::vector<std::vector<int>> splitCluster(const pcl::PointCloud<PointNT>& cloud, const std::vector<int>& cluster,
                                           const ClusterParams& params, const TablePlane* plane)
{
  (void)cloud;
  (void)params;
  (void)plane;
  return {cluster};
}

#define TABLETOP_INSTANTIATE(T)                                                                              \
  template std::vector<std::vector<int>> splitCluster<T>(const pcl::PointCloud<T>&, const std::vector<int>&, \
                                                         const ClusterParams&, const TablePlane*);
TABLETOP_FOR_NORMAL_TYPES(TABLETOP_INSTANTIATE)
#undef TABLETOP_INSTANTIATE

}  // namespace detail
}  // namespace tabletop
