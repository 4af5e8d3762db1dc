#include <tabletop_segmentation/stages.h>

#include "geometry2d.h"
#include "point_access.h"

#include <algorithm>
#include <cmath>

namespace tabletop
{

template <typename PointT>
std::vector<ObjectInfo> computeObjects(const pcl::PointCloud<PointT>& input, const std::vector<uint32_t>& labels,
                                       uint32_t num_labels, const TablePlane& plane, const TableHull& hull)
{
  std::vector<ObjectInfo> objects(num_labels);
  if (num_labels == 0 || labels.size() != input.size())
    return {};
  for (uint32_t k = 0; k < num_labels; ++k)
    objects[k].label = k + 1;
  for (std::size_t i = 0; i < labels.size(); ++i)
  {
    const uint32_t l = labels[i];
    if (l == 0 || l > num_labels || !detail::finiteXYZ(input[i]))
      continue;
    objects[l - 1].indices.push_back(static_cast<int>(i));
  }

  // Table frame: from the hull if there is one, else from the plane alone.
  Eigen::Isometry3f table = hull.pose;
  if (!hull.valid())
  {
    const Eigen::Vector3f n = plane.coefficients.head<3>().normalized();
    Eigen::Vector3f u, v;
    detail::planeBasis(n, u, v);
    table = Eigen::Isometry3f::Identity();
    table.linear().col(0) = u;
    table.linear().col(1) = v;
    table.linear().col(2) = n;
    table.translation() = -plane.coefficients[3] * n;
  }
  const Eigen::Isometry3f to_table = table.inverse();

  for (ObjectInfo& o : objects)
  {
    o.point_count = o.indices.size();
    if (o.indices.empty())
      continue;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    double r = 0, g = 0, b = 0, inten = 0;
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max());
    Eigen::Vector3f hi = -lo;
    std::vector<Eigen::Vector2f> xy;
    const std::size_t stride = std::max<std::size_t>(1, o.indices.size() / 4000);
    xy.reserve(o.indices.size() / stride + 1);
    for (std::size_t m = 0; m < o.indices.size(); ++m)
    {
      const PointT& p = input[o.indices[m]];
      const Eigen::Vector3f q(p.x, p.y, p.z);
      sum += q.cast<double>();
      const Eigen::Vector3f t = to_table * q;
      lo = lo.cwiseMin(t);
      hi = hi.cwiseMax(t);
      if (m % stride == 0)
        xy.push_back(t.head<2>());
      if constexpr (detail::hasColor<PointT>())
      {
        r += p.r;
        g += p.g;
        b += p.b;
      }
      if constexpr (detail::hasIntensity<PointT>())
        inten += p.intensity;
    }
    const double n = static_cast<double>(o.indices.size());
    o.centroid = (sum / n).cast<float>();
    o.aabb_min = lo;
    o.aabb_max = hi;
    if constexpr (detail::hasColor<PointT>())
    {
      o.has_color = true;
      o.r = static_cast<uint8_t>(std::lround(r / n));
      o.g = static_cast<uint8_t>(std::lround(g / n));
      o.b = static_cast<uint8_t>(std::lround(b / n));
    }
    if constexpr (detail::hasIntensity<PointT>())
    {
      o.has_intensity = true;
      o.intensity = static_cast<float>(inten / n);
    }
    // Oriented box: minimum-area rectangle of the footprint, z from the table (when the object
    // reaches down to within 2 cm of it: it stands there) to its top.
    const std::vector<Eigen::Vector2f> fp = detail::convexHull2d(std::move(xy));
    Eigen::Vector2f c, xdir, size;
    detail::minAreaRect(fp, c, xdir, size);
    const float zlo = lo.z() < 0.02f ? 0.f : lo.z();
    const float zhi = std::max(hi.z(), zlo);
    Eigen::Isometry3f box = Eigen::Isometry3f::Identity();
    box.linear() = Eigen::AngleAxisf(std::atan2(xdir.y(), xdir.x()), Eigen::Vector3f::UnitZ()).toRotationMatrix();
    box.translation() = Eigen::Vector3f(c.x(), c.y(), 0.5f * (zlo + zhi));
    o.box_pose = table * box;
    o.box_dimensions = Eigen::Vector3f(size.x(), size.y(), zhi - zlo);
  }
  return objects;
}

#define TABLETOP_INSTANTIATE(T)                                                                                 \
  template std::vector<ObjectInfo> computeObjects<T>(const pcl::PointCloud<T>&, const std::vector<uint32_t>&, \
                                                     uint32_t, const TablePlane&, const TableHull&);
TABLETOP_FOR_ALL_TYPES(TABLETOP_INSTANTIATE)
#undef TABLETOP_INSTANTIATE

}  // namespace tabletop
