#include <tabletop_segmentation/stages.h>

#include <algorithm>
#include <cmath>

#include "geometry2d.h"
#include "point_access.h"

namespace tabletop
{
namespace detail
{

void planeBasis(const Eigen::Vector3f& n, Eigen::Vector3f& u, Eigen::Vector3f& v)
{
  const Eigen::Vector3f ref = std::fabs(n.x()) < 0.9f ? Eigen::Vector3f::UnitX() : Eigen::Vector3f::UnitY();
  u = (ref - n * n.dot(ref)).normalized();
  v = n.cross(u);
}

static float cross2(const Eigen::Vector2f& o, const Eigen::Vector2f& a, const Eigen::Vector2f& b)
{
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

namespace
{
// Akl-Toussaint: the points that are extreme along 8 directions (45 degrees apart) are hull vertices
// in counter-clockwise order; whatever lies strictly inside their octagon cannot be a hull vertex.
// For a table (tens of thousands of points) that drops nearly all of them before the sort.
void dropInterior(std::vector<Eigen::Vector2f>& pts)
{
  if (pts.size() < 64) return;
  // Four projections (x, x + y, y, y - x), each point's largest and smallest: the 8 directions
  // 0, 45, ..., 315 degrees, counter-clockwise, with half the arithmetic. Ties keep the first point.
  std::size_t hi[4] = {0, 0, 0, 0}, lo[4] = {0, 0, 0, 0};
  auto project = [](const Eigen::Vector2f& p, float v[4])
  { v[0] = p.x(), v[1] = p.x() + p.y(), v[2] = p.y(), v[3] = p.y() - p.x(); };
  float vhi[4], vlo[4];
  project(pts[0], vhi);
  project(pts[0], vlo);
  for (std::size_t i = 1; i < pts.size(); ++i)
  {
    float v[4];
    project(pts[i], v);
    for (int k = 0; k < 4; ++k)
    {
      if (v[k] > vhi[k]) vhi[k] = v[k], hi[k] = i;
      if (v[k] < vlo[k]) vlo[k] = v[k], lo[k] = i;
    }
  }
  // Counter-clockwise from +x: max x, max x+y, max y, max y-x, min x, min x+y, min y, min y-x.
  const std::size_t best[8] = {hi[0], hi[1], hi[2], hi[3], lo[0], lo[1], lo[2], lo[3]};
  std::vector<Eigen::Vector2f> octagon;
  for (std::size_t k : best)
    if (octagon.empty() || pts[k] != octagon.back()) octagon.push_back(pts[k]);
  while (octagon.size() > 1 && octagon.front() == octagon.back()) octagon.pop_back();
  if (octagon.size() < 3) return;
  // Each edge's origin and direction once (cross2's own arithmetic, so the same answers), without a
  // modulo per edge and point.
  const std::size_t m = octagon.size();
  float ox[8], oy[8], ex[8], ey[8];
  for (std::size_t e = 0; e < m; ++e)
  {
    const Eigen::Vector2f& o = octagon[e];
    const Eigen::Vector2f& a = octagon[e + 1 < m ? e + 1 : 0];
    ox[e] = o.x(), oy[e] = o.y(), ex[e] = a.x() - o.x(), ey[e] = a.y() - o.y();
  }
  auto inside = [&](const Eigen::Vector2f& p)
  {
    for (std::size_t e = 0; e < m; ++e)
      if (ex[e] * (p.y() - oy[e]) - ey[e] * (p.x() - ox[e]) <= 0) return false;
    return true;
  };
  pts.erase(std::remove_if(pts.begin(), pts.end(), inside), pts.end());
}
}  // namespace

std::vector<Eigen::Vector2f> convexHull2d(std::vector<Eigen::Vector2f> pts)
{
  dropInterior(pts);
  std::sort(pts.begin(), pts.end(),
            [](const Eigen::Vector2f& a, const Eigen::Vector2f& b)
            { return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y()); });
  pts.erase(std::unique(pts.begin(), pts.end()), pts.end());
  if (pts.size() < 3) return pts;
  std::vector<Eigen::Vector2f> h(2 * pts.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < pts.size(); ++i)
  {
    while (k >= 2 && cross2(h[k - 2], h[k - 1], pts[i]) <= 0) --k;
    h[k++] = pts[i];
  }
  for (std::size_t i = pts.size() - 1, t = k + 1; i > 0; --i)
  {
    while (k >= t && cross2(h[k - 2], h[k - 1], pts[i - 1]) <= 0) --k;
    h[k++] = pts[i - 1];
  }
  h.resize(k - 1);
  return h;
}

Eigen::Vector2f polygonCentroid(const std::vector<Eigen::Vector2f>& poly)
{
  double a = 0, cx = 0, cy = 0;
  for (std::size_t i = 0; i < poly.size(); ++i)
  {
    const Eigen::Vector2f& p = poly[i];
    const Eigen::Vector2f& q = poly[(i + 1) % poly.size()];
    const double c = static_cast<double>(p.x()) * q.y() - static_cast<double>(q.x()) * p.y();
    a += c;
    cx += (p.x() + q.x()) * c;
    cy += (p.y() + q.y()) * c;
  }
  if (std::fabs(a) < 1e-12)
  {
    Eigen::Vector2f m = Eigen::Vector2f::Zero();
    for (const auto& p : poly) m += p;
    return poly.empty() ? m : Eigen::Vector2f(m / static_cast<float>(poly.size()));
  }
  return Eigen::Vector2f(static_cast<float>(cx / (3 * a)), static_cast<float>(cy / (3 * a)));
}

void minAreaRect(const std::vector<Eigen::Vector2f>& hull, Eigen::Vector2f& center, Eigen::Vector2f& xdir,
                 Eigen::Vector2f& size)
{
  center = Eigen::Vector2f::Zero();
  xdir = Eigen::Vector2f::UnitX();
  size = Eigen::Vector2f::Zero();
  if (hull.empty()) return;
  if (hull.size() < 3)
  {
    center = hull.front();
    if (hull.size() == 2)
    {
      const Eigen::Vector2f d = hull[1] - hull[0];
      center = 0.5f * (hull[0] + hull[1]);
      if (d.norm() > 0) xdir = d.normalized();
      size = Eigen::Vector2f(d.norm(), 0.f);
    }
    return;
  }
  float best_area = std::numeric_limits<float>::max();
  for (std::size_t i = 0; i < hull.size(); ++i)
  {
    Eigen::Vector2f e = hull[(i + 1) % hull.size()] - hull[i];
    const float len = e.norm();
    if (len < 1e-9f) continue;
    e /= len;
    const Eigen::Vector2f f(-e.y(), e.x());
    float min_e = std::numeric_limits<float>::max(), max_e = -min_e, min_f = min_e, max_f = -min_e;
    for (const auto& p : hull)
    {
      const float a = p.dot(e), b = p.dot(f);
      min_e = std::min(min_e, a), max_e = std::max(max_e, a);
      min_f = std::min(min_f, b), max_f = std::max(max_f, b);
    }
    const float area = (max_e - min_e) * (max_f - min_f);
    if (area < best_area)
    {
      best_area = area;
      center = e * (0.5f * (min_e + max_e)) + f * (0.5f * (min_f + max_f));
      if (max_e - min_e >= max_f - min_f)
      {
        xdir = e;
        size = Eigen::Vector2f(max_e - min_e, max_f - min_f);
      }
      else
      {
        xdir = f;
        size = Eigen::Vector2f(max_f - min_f, max_e - min_e);
      }
    }
  }
  // Canonical sign, so the same rectangle always gives the same frame.
  if (xdir.x() < 0 || (xdir.x() == 0 && xdir.y() < 0)) xdir = -xdir;
}

bool insideConvex(const std::vector<Eigen::Vector2f>& poly, const Eigen::Vector2f& q)
{
  if (poly.size() < 3) return false;
  for (std::size_t i = 0; i < poly.size(); ++i)
    if (cross2(poly[i], poly[(i + 1) % poly.size()], q) < 0) return false;
  return true;
}

}  // namespace detail

namespace
{

/// Fills hull.pose and hull.size from CCW 3D vertices on the plane.
void tableFrame(const TablePlane& plane, TableHull& hull)
{
  const Eigen::Vector3f n = plane.coefficients.head<3>();
  Eigen::Vector3f u, v;
  detail::planeBasis(n, u, v);
  std::vector<Eigen::Vector2f> poly;
  poly.reserve(hull.vertices.size());
  Eigen::Vector3f origin3 = -plane.coefficients[3] * n;  // a point on the plane
  for (const auto& p : hull.vertices) poly.emplace_back((p - origin3).dot(u), (p - origin3).dot(v));
  Eigen::Vector2f c_rect, xdir, size;
  detail::minAreaRect(poly, c_rect, xdir, size);
  const Eigen::Vector2f c = detail::polygonCentroid(poly);
  Eigen::Matrix3f R;
  R.col(0) = (u * xdir.x() + v * xdir.y()).normalized();
  R.col(2) = n;
  R.col(1) = n.cross(R.col(0));
  hull.pose = Eigen::Isometry3f::Identity();
  hull.pose.linear() = R;
  hull.pose.translation() = origin3 + u * c.x() + v * c.y();
  hull.size = size;
}

}  // namespace

template <typename PointT>
TableHull computeTableHull(const pcl::PointCloud<PointT>& cloud, const std::vector<int>& inliers,
                           const TablePlane& plane, const HullParams& params)
{
  validate(params);
  TableHull hull;
  if (!plane.found && plane.coefficients.head<3>().norm() < 0.5f) return hull;
  const Eigen::Vector3f n = plane.coefficients.head<3>().normalized();
  Eigen::Vector3f u, v;
  detail::planeBasis(n, u, v);
  std::vector<Eigen::Vector2f> pts;
  pts.reserve(inliers.size());
  for (int i : inliers)
  {
    if (i < 0 || static_cast<std::size_t>(i) >= cloud.size() || !detail::finiteXYZ(cloud[i])) continue;
    const Eigen::Vector3f p(cloud[i].x, cloud[i].y, cloud[i].z);
    pts.emplace_back(p.dot(u), p.dot(v));
  }
  std::vector<Eigen::Vector2f> poly = detail::convexHull2d(std::move(pts));
  if (poly.size() < 3) return hull;
  // Scale about the centroid, then offset every edge outwards by the padding (miter join).
  const Eigen::Vector2f c = detail::polygonCentroid(poly);
  for (auto& p : poly) p = c + static_cast<float>(params.scale) * (p - c);
  if (params.padding != 0.0)
  {
    const std::size_t m = poly.size();
    std::vector<Eigen::Vector2f> out(m);
    for (std::size_t i = 0; i < m; ++i)
    {
      const Eigen::Vector2f& prev = poly[(i + m - 1) % m];
      const Eigen::Vector2f& cur = poly[i];
      const Eigen::Vector2f& next = poly[(i + 1) % m];
      const Eigen::Vector2f e1 = (cur - prev).normalized(), e2 = (next - cur).normalized();
      const Eigen::Vector2f n1(e1.y(), -e1.x()), n2(e2.y(), -e2.x());  // outward for CCW
      const float denom = std::max(0.05f, 1.f + n1.dot(n2));
      out[i] = cur + static_cast<float>(params.padding) * (n1 + n2) / denom;
    }
    poly = detail::convexHull2d(out);
    if (poly.size() < 3) return hull;
  }
  const float d = plane.coefficients[3] / plane.coefficients.head<3>().norm();
  for (const auto& p : poly) hull.vertices.push_back(u * p.x() + v * p.y() - d * n);
  TablePlane unit = plane;
  unit.coefficients.head<3>() = n;
  unit.coefficients[3] = d;
  tableFrame(unit, hull);
  return hull;
}

bool tableFromHullVertices(const std::vector<Eigen::Vector3f>& vertices, TablePlane& plane, TableHull& hull)
{
  if (vertices.size() < 3) return false;
  // Newell's normal: its direction follows the vertex order (CCW seen from above -> up).
  Eigen::Vector3f n = Eigen::Vector3f::Zero();
  Eigen::Vector3f c = Eigen::Vector3f::Zero();
  for (std::size_t i = 0; i < vertices.size(); ++i)
  {
    const Eigen::Vector3f& a = vertices[i];
    const Eigen::Vector3f& b = vertices[(i + 1) % vertices.size()];
    n += Eigen::Vector3f((a.y() - b.y()) * (a.z() + b.z()), (a.z() - b.z()) * (a.x() + b.x()),
                         (a.x() - b.x()) * (a.y() + b.y()));
    c += a;
  }
  if (!n.allFinite() || n.norm() < 1e-12f) return false;
  n.normalize();
  c /= static_cast<float>(vertices.size());
  plane = TablePlane();
  plane.found = true;
  plane.coefficients.head<3>() = n;
  plane.coefficients[3] = -n.dot(c);
  plane.axis_used = n;
  plane.axis_source = "hull";
  hull = TableHull();
  for (const auto& p : vertices) hull.vertices.push_back(p - n * (n.dot(p) + plane.coefficients[3]));
  tableFrame(plane, hull);
  return true;
}

#define TABLETOP_INSTANTIATE(T)                                                                                 \
  template TableHull computeTableHull<T>(const pcl::PointCloud<T>&, const std::vector<int>&, const TablePlane&, \
                                         const HullParams&);
TABLETOP_FOR_ALL_TYPES(TABLETOP_INSTANTIATE)
#undef TABLETOP_INSTANTIATE

}  // namespace tabletop
