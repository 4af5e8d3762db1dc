#include <tabletop_segmentation/stages.h>

#include "geometry2d.h"
#include "point_access.h"

namespace tabletop
{

template <typename PointT>
std::vector<int> extractPrism(const pcl::PointCloud<PointT>& cloud, const TablePlane& plane, const TableHull& hull,
                              const PrismParams& params)
{
  validate(params);
  std::vector<int> out;
  if (!hull.valid()) return out;
  // Work in the table frame: z is the height, the hull is a convex CCW polygon in x/y.
  const Eigen::Isometry3f to_table = hull.pose.inverse();
  std::vector<Eigen::Vector2f> poly;
  poly.reserve(hull.vertices.size());
  for (const auto& v : hull.vertices) poly.push_back((to_table * v).head<2>());
  // Edge half-planes: a*x + b*y + c >= 0 inside.
  struct Edge
  {
    float a, b, c;
  };
  std::vector<Edge> edges;
  for (std::size_t i = 0; i < poly.size(); ++i)
  {
    const Eigen::Vector2f& p = poly[i];
    const Eigen::Vector2f& q = poly[(i + 1) % poly.size()];
    edges.push_back({-(q.y() - p.y()), q.x() - p.x(), (q.y() - p.y()) * p.x() - (q.x() - p.x()) * p.y()});
  }
  const Eigen::Vector3f n = plane.coefficients.head<3>();
  const float d = plane.coefficients[3];
  const float hmin = static_cast<float>(params.height_min), hmax = static_cast<float>(params.height_max);
  for (std::size_t i = 0; i < cloud.size(); ++i)
  {
    const PointT& pt = cloud[i];
    if (!detail::finiteXYZ(pt)) continue;
    const Eigen::Vector3f p(pt.x, pt.y, pt.z);
    const float h = n.dot(p) + d;
    if (h < hmin || h > hmax) continue;
    const Eigen::Vector3f t = to_table * p;
    bool inside = true;
    for (const Edge& e : edges)
      if (e.a * t.x() + e.b * t.y() + e.c < 0)
      {
        inside = false;
        break;
      }
    if (inside) out.push_back(static_cast<int>(i));
  }
  return out;
}

#define TABLETOP_INSTANTIATE(T)                                                                             \
  template std::vector<int> extractPrism<T>(const pcl::PointCloud<T>&, const TablePlane&, const TableHull&, \
                                            const PrismParams&);
TABLETOP_FOR_ALL_TYPES(TABLETOP_INSTANTIATE)
#undef TABLETOP_INSTANTIATE

}  // namespace tabletop
