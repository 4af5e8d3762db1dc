#include <tabletop_segmentation/primitives.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "geometry2d.h"
#include "point_access.h"

namespace tabletop
{

const char* Primitive::typeName() const
{
  switch (type)
  {
    case Type::Box:
      return "box";
    case Type::Cylinder:
      return "cylinder";
    case Type::None:
    default:
      return "none";
  }
}

namespace
{

/// Points evenly spaced along a closed polygon. The residuals are taken over these rather than over
/// the hull's vertices, whose density follows the noise, not the shape.
std::vector<Eigen::Vector2f> sampleOutline(const std::vector<Eigen::Vector2f>& poly, float spacing)
{
  double perimeter = 0.0;
  for (std::size_t i = 0; i < poly.size(); ++i) perimeter += (poly[(i + 1) % poly.size()] - poly[i]).norm();
  const double n_wanted = std::clamp(perimeter / std::max(spacing, 1e-4f), 16.0, 1024.0);
  const double step = perimeter / n_wanted;
  std::vector<Eigen::Vector2f> out;
  out.reserve(static_cast<std::size_t>(n_wanted) + poly.size());
  double carry = 0.0;  // distance into the current edge where the next sample falls
  for (std::size_t i = 0; i < poly.size(); ++i)
  {
    const Eigen::Vector2f a = poly[i], b = poly[(i + 1) % poly.size()];
    const double len = (b - a).norm();
    double t = carry;
    for (; t < len; t += step) out.push_back(a + (b - a) * static_cast<float>(t / len));
    carry = t - len;
  }
  return out;
}

/// Distance of q to the outline of the axis-aligned rectangle [-half, half].
float rectangleDistance(const Eigen::Vector2f& q, const Eigen::Vector2f& half)
{
  const Eigen::Vector2f d = q.cwiseAbs() - half;
  const float outside = d.cwiseMax(0.f).norm();
  const float inside = std::min(std::max(d.x(), d.y()), 0.f);
  return std::abs(outside + inside);
}

/// Least-squares circle: algebraic (Kasa) start, then Gauss-Newton on the geometric distances
/// (the algebraic fit alone shrinks circles fitted to arcs). False for degenerate input.
bool fitCircle(const std::vector<Eigen::Vector2f>& pts, Eigen::Vector2d& center, double& radius)
{
  if (pts.size() < 3) return false;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : pts) mean += p.cast<double>();
  mean /= static_cast<double>(pts.size());
  Eigen::MatrixXd A(pts.size(), 3);
  Eigen::VectorXd b(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i)
  {
    const Eigen::Vector2d q = pts[i].cast<double>() - mean;
    A(i, 0) = q.x();
    A(i, 1) = q.y();
    A(i, 2) = 1.0;
    b(i) = -q.squaredNorm();
  }
  const Eigen::Vector3d s = A.colPivHouseholderQr().solve(b);
  Eigen::Vector2d c(-0.5 * s(0), -0.5 * s(1));
  double r2 = c.squaredNorm() - s(2);
  if (!(r2 > 0.0) || !std::isfinite(r2)) return false;
  double r = std::sqrt(r2);
  for (int iter = 0; iter < 10; ++iter)
  {
    Eigen::Matrix3d JtJ = Eigen::Matrix3d::Zero();
    Eigen::Vector3d Jtr = Eigen::Vector3d::Zero();
    for (const auto& p : pts)
    {
      const Eigen::Vector2d q = p.cast<double>() - mean - c;
      const double d = q.norm();
      if (d < 1e-9) continue;
      const Eigen::Vector3d J(-q.x() / d, -q.y() / d, -1.0);
      const double res = d - r;
      JtJ += J * J.transpose();
      Jtr += J * res;
    }
    const Eigen::Vector3d delta = JtJ.ldlt().solve(-Jtr);
    if (!delta.allFinite()) break;
    c += delta.head<2>();
    r += delta(2);
    if (delta.norm() < 1e-7) break;
  }
  if (!(r > 0.0) || !std::isfinite(r) || !c.allFinite()) return false;
  center = c + mean;
  radius = r;
  return true;
}

/// The q-quantile of v (reorders v).
float quantile(std::vector<float>& v, double q)
{
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(q * double(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

/// Trimmed extent of the points along the direction at angle a: [lo, hi] between the q and 1-q
/// quantiles, for u (along a) and v (across). The range noise of a depth camera scatters a face's
/// points by millimeters along the ray; the outermost of them would make the box that much bigger.
struct Extent
{
  float u_lo, u_hi, v_lo, v_hi;
  float area() const { return (u_hi - u_lo) * (v_hi - v_lo); }
};

Extent trimmedExtent(const std::vector<Eigen::Vector2f>& xy, float a, double q, std::vector<float>& u,
                     std::vector<float>& v)
{
  const float c = std::cos(a), s = std::sin(a);
  u.resize(xy.size());
  v.resize(xy.size());
  for (std::size_t i = 0; i < xy.size(); ++i)
  {
    u[i] = c * xy[i].x() + s * xy[i].y();
    v[i] = -s * xy[i].x() + c * xy[i].y();
  }
  Extent e;
  e.u_lo = quantile(u, q);
  e.u_hi = quantile(u, 1.0 - q);
  e.v_lo = quantile(v, q);
  e.v_hi = quantile(v, 1.0 - q);
  return e;
}

template <typename PointT>
Primitive fitOne(const pcl::PointCloud<PointT>& input, const ObjectInfo& o, const PrimitiveParams& params)
{
  Primitive out;
  if (o.indices.size() < 3) return out;
  // The object's box frame: z along the table normal, origin at the box center.
  const Eigen::Isometry3f to_local = o.box_pose.inverse();
  const std::size_t stride = std::max<std::size_t>(1, o.indices.size() / 4000);
  std::vector<Eigen::Vector2f> xy;
  std::vector<float> z;
  xy.reserve(o.indices.size() / stride + 1);
  z.reserve(o.indices.size() / stride + 1);
  for (std::size_t m = 0; m < o.indices.size(); m += stride)
  {
    const std::size_t i = static_cast<std::size_t>(o.indices[m]);
    if (i >= input.size()) continue;
    const PointT& p = input[i];
    if (!detail::finiteXYZ(p)) continue;
    const Eigen::Vector3f l = to_local * Eigen::Vector3f(p.x, p.y, p.z);
    xy.push_back(l.head<2>());
    z.push_back(l.z());
  }
  if (xy.size() < 3) return out;

  // Height: trimmed top; the bottom on the table when the object reaches within 2 cm of it (the
  // box frame's origin is half the object's box height above its bottom, which is then the table).
  const float table_z = -0.5f * o.box_dimensions.z();
  const float z_lo = quantile(z, params.trim), z_hi = quantile(z, 1.0 - params.trim);
  const float bottom = z_lo - table_z < 0.02f ? table_z : z_lo;
  const float top = std::max(z_hi, bottom + 1e-3f);

  // Box: the orientation whose trimmed extents have the least area, searched in 5 degree steps
  // over a quarter turn, then in 0.5 degree steps around the best, on at most 400 points.
  std::vector<Eigen::Vector2f> few;
  const std::size_t few_stride = std::max<std::size_t>(1, xy.size() / 400);
  for (std::size_t m = 0; m < xy.size(); m += few_stride) few.push_back(xy[m]);
  std::vector<float> u, v;
  const float deg = static_cast<float>(M_PI / 180.0);
  float best_a = 0.f, best_area = std::numeric_limits<float>::max();
  for (int k = 0; k < 18; ++k)
  {
    const float a = 5.f * k * deg;
    const float area = trimmedExtent(few, a, params.trim, u, v).area();
    if (area < best_area) best_area = area, best_a = a;
  }
  const float coarse = best_a;
  for (int k = -5; k <= 5; ++k)
  {
    const float a = coarse + 0.5f * k * deg;
    const float area = trimmedExtent(few, a, params.trim, u, v).area();
    if (area < best_area) best_area = area, best_a = a;
  }
  const Extent e = trimmedExtent(xy, best_a, params.trim, u, v);
  const Eigen::Rotation2Df rot(best_a);
  const Eigen::Vector2f box_center = rot * Eigen::Vector2f(0.5f * (e.u_lo + e.u_hi), 0.5f * (e.v_lo + e.v_hi));
  const Eigen::Vector2f half(0.5f * (e.u_hi - e.u_lo), 0.5f * (e.v_hi - e.v_lo));

  const std::vector<Eigen::Vector2f> hull = detail::convexHull2d(std::move(xy));
  if (hull.size() < 3) return out;
  const std::vector<Eigen::Vector2f> outline = sampleOutline(hull, params.outline_spacing);

  // The residuals compare the outline with the solid fitted to that same outline: the circle's
  // least squares, and the outline's own minimum-area rectangle (the object's box). The trimmed
  // rectangle above gives the box's size, not its residual: the outline reaches past it by the
  // range noise, which the circle fit follows, so comparing with it would favour the cylinder.
  const Eigen::Vector2f hull_half = 0.5f * o.box_dimensions.head<2>();
  double box_sq = 0.0;
  for (const auto& q : outline)
  {
    const float d = rectangleDistance(q, hull_half);
    box_sq += double(d) * d;
  }
  out.box_residual = static_cast<float>(std::sqrt(box_sq / outline.size()));

  Eigen::Vector2d center;
  double radius = 0.0;
  out.cylinder_residual = std::numeric_limits<float>::infinity();
  if (fitCircle(outline, center, radius))
  {
    double cyl_sq = 0.0;
    for (const auto& q : outline)
    {
      const double d = (q.cast<double>() - center).norm() - radius;
      cyl_sq += d * d;
    }
    out.cylinder_residual = static_cast<float>(std::sqrt(cyl_sq / outline.size()));
  }

  const float mid = 0.5f * (bottom + top), height = top - bottom;
  if (out.cylinder_residual < out.box_residual)
  {
    out.type = Primitive::Type::Cylinder;
    out.pose = o.box_pose * Eigen::Translation3f(float(center.x()), float(center.y()), mid);
    const float d = static_cast<float>(2.0 * radius);
    out.dimensions = Eigen::Vector3f(d, d, height);
    out.residual = out.cylinder_residual;
  }
  else
  {
    out.type = Primitive::Type::Box;
    out.pose = o.box_pose * Eigen::Translation3f(box_center.x(), box_center.y(), mid) *
               Eigen::AngleAxisf(best_a, Eigen::Vector3f::UnitZ());
    out.dimensions = Eigen::Vector3f(2.f * half.x(), 2.f * half.y(), height);
    out.residual = out.box_residual;
  }
  return out;
}

}  // namespace

template <typename PointT>
std::vector<Primitive> fitPrimitives(const pcl::PointCloud<PointT>& input, const std::vector<ObjectInfo>& objects,
                                     const PrimitiveParams& params)
{
  std::vector<Primitive> out;
  out.reserve(objects.size());
  for (const auto& o : objects) out.push_back(fitOne(input, o, params));
  return out;
}

Primitive tablePrimitive(const TableHull& hull, const PrimitiveParams& params)
{
  Primitive p;
  if (!hull.valid()) return p;
  p.type = Primitive::Type::Box;
  p.pose = hull.pose * Eigen::Translation3f(0.f, 0.f, -0.5f * params.table_thickness);
  p.dimensions = Eigen::Vector3f(hull.size.x(), hull.size.y(), params.table_thickness);
  return p;
}

#define TABLETOP_INSTANTIATE(T)                                                                               \
  template std::vector<Primitive> fitPrimitives<T>(const pcl::PointCloud<T>&, const std::vector<ObjectInfo>&, \
                                                   const PrimitiveParams&);
TABLETOP_FOR_ALL_TYPES(TABLETOP_INSTANTIATE)
#undef TABLETOP_INSTANTIATE

}  // namespace tabletop
