#include <tabletop_segmentation/stages.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "geometry2d.h"
#include "point_access.h"

namespace tabletop
{

template <typename PointT>
std::vector<ObjectInfo> computeObjects(const pcl::PointCloud<PointT>& input, const std::vector<uint32_t>& labels,
                                       uint32_t num_labels, const TablePlane& plane, const TableHull& hull)
{
  std::vector<ObjectInfo> objects(num_labels);
  if (num_labels == 0 || labels.size() != input.size()) return {};
  for (uint32_t k = 0; k < num_labels; ++k) objects[k].label = k + 1;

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

  // One sweep over the cloud gathers every object's indices and sums: each point is read once
  // (a loop per object over its indices read the full-resolution cloud a second time, from memory).
  // An object's points are still added in increasing index order, so the sums are the same.
  struct Sums
  {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    double r = 0, g = 0, b = 0, inten = 0;
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max());
    Eigen::Vector3f hi = Eigen::Vector3f::Constant(-std::numeric_limits<float>::max());
  };
  std::vector<Sums> sums(num_labels);
  const std::size_t n_points = labels.size();
  for (std::size_t i = 0; i < n_points; ++i)
  {
    // Most points are no object's: eight unlabelled points at a time are skipped with one test.
    if ((i & 7) == 0)
      while (i + 8 <= n_points)
      {
        uint64_t w[4];
        std::memcpy(w, labels.data() + i, sizeof w);
        if ((w[0] | w[1] | w[2] | w[3]) != 0) break;
        i += 8;
      }
    if (i >= n_points) break;
    const uint32_t l = labels[i];
    if (l == 0 || l > num_labels) continue;
    const PointT& p = input[i];
    if (!detail::finiteXYZ(p)) continue;
    objects[l - 1].indices.push_back(static_cast<int>(i));
    Sums& a = sums[l - 1];
    const Eigen::Vector3f q(p.x, p.y, p.z);
    a.sum += q.cast<double>();
    const Eigen::Vector3f t = to_table * q;
    a.lo = a.lo.cwiseMin(t);
    a.hi = a.hi.cwiseMax(t);
    if constexpr (detail::hasColor<PointT>())
    {
      a.r += p.r;
      a.g += p.g;
      a.b += p.b;
    }
    if constexpr (detail::hasIntensity<PointT>()) a.inten += p.intensity;
  }

  for (uint32_t k = 0; k < num_labels; ++k)
  {
    ObjectInfo& o = objects[k];
    o.point_count = o.indices.size();
    if (o.indices.empty()) continue;
    const Eigen::Vector3d& sum = sums[k].sum;
    const double r = sums[k].r, g = sums[k].g, b = sums[k].b, inten = sums[k].inten;
    const Eigen::Vector3f& lo = sums[k].lo;
    const Eigen::Vector3f& hi = sums[k].hi;
    // The footprint from every stride-th point (at most about 4000).
    const std::size_t stride = std::max<std::size_t>(1, o.indices.size() / 4000);
    std::vector<Eigen::Vector2f> xy;
    xy.reserve(o.indices.size() / stride + 1);
    for (std::size_t m = 0; m < o.indices.size(); m += stride)
    {
      const PointT& p = input[o.indices[m]];
      xy.push_back((to_table * Eigen::Vector3f(p.x, p.y, p.z)).head<2>());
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

#define TABLETOP_INSTANTIATE(T)                                                                               \
  template std::vector<ObjectInfo> computeObjects<T>(const pcl::PointCloud<T>&, const std::vector<uint32_t>&, \
                                                     uint32_t, const TablePlane&, const TableHull&);
TABLETOP_FOR_ALL_TYPES(TABLETOP_INSTANTIATE)
#undef TABLETOP_INSTANTIATE

}  // namespace tabletop
