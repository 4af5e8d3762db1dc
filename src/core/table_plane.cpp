#include <tabletop_segmentation/stages.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <random>

#include "plane_distance.h"
#include "point_access.h"
#include "ransac_iterations.h"

namespace tabletop
{
namespace
{

constexpr double kDegToRad = M_PI / 180.0;

template <typename PointNT>
bool validNormalPoint(const PointNT& p)
{
  return detail::finiteXYZ(p) && std::isfinite(p.normal_x) && std::isfinite(p.normal_y) && std::isfinite(p.normal_z);
}

/// Least-squares plane through the given points (PCA); normal oriented along `up`.
bool fitPlane(const std::vector<Eigen::Vector3f>& pts, const Eigen::Vector3f& up, Eigen::Vector4f& plane)
{
  if (pts.size() < 3) return false;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : pts) mean += p.cast<double>();
  mean /= static_cast<double>(pts.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : pts)
  {
    const Eigen::Vector3d d = p.cast<double>() - mean;
    cov += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  if (es.info() != Eigen::Success) return false;
  Eigen::Vector3d n = es.eigenvectors().col(0);
  if (n.cast<float>().dot(up) < 0) n = -n;
  plane.head<3>() = n.cast<float>();
  plane[3] = static_cast<float>(-n.dot(mean));
  return true;
}

}  // namespace

namespace
{

/// Dominant normal direction among the (subsampled) normals within the cone around `prior`, and
/// how many normals support it (within 8 degrees). False if the cone holds too few normals.
template <typename PointNT>
bool dominantNormal(const pcl::PointCloud<PointNT>& cloud, const Eigen::Vector3f& prior, float cos_max,
                    Eigen::Vector3f& axis, std::size_t& support)
{
  std::vector<Eigen::Vector3f> cand;
  const std::size_t stride = std::max<std::size_t>(1, cloud.size() / 2000);
  for (std::size_t i = 0; i < cloud.size(); i += stride)
  {
    const PointNT& p = cloud[i];
    if (!validNormalPoint(p)) continue;
    const Eigen::Vector3f n(p.normal_x, p.normal_y, p.normal_z);
    if (n.dot(prior) >= cos_max) cand.push_back(n);
  }
  if (cand.size() < 10) return false;
  // The seed with most neighbours within 8 degrees, then mean shift.
  const float cos_win = static_cast<float>(std::cos(8.0 * kDegToRad));
  const std::size_t seed_stride = std::max<std::size_t>(1, cand.size() / 60);
  std::size_t best = 0, best_count = 0;
  for (std::size_t s = 0; s < cand.size(); s += seed_stride)
  {
    std::size_t c = 0;
    for (const auto& n : cand) c += n.dot(cand[s]) >= cos_win;
    if (c > best_count) best_count = c, best = s;
  }
  Eigen::Vector3f a = cand[best];
  for (int it = 0; it < 5; ++it)
  {
    Eigen::Vector3f sum = Eigen::Vector3f::Zero();
    for (const auto& n : cand)
      if (n.dot(a) >= cos_win) sum += n;
    if (sum.norm() < 1e-6f) break;
    a = sum.normalized();
  }
  support = 0;
  for (const auto& n : cand) support += n.dot(a) >= cos_win;
  axis = a;
  return true;
}

}  // namespace

template <typename PointNT>
bool estimateUpAxis(const pcl::PointCloud<PointNT>& cloud, const PlaneParams& params, Eigen::Vector3f& axis)
{
  Eigen::Vector3f prior(params.axis_x, params.axis_y, params.axis_z);
  prior.normalize();
  const float cos_max = static_cast<float>(std::cos(params.auto_axis_max_angle_deg * kDegToRad));
  // Normals face the sensor, and a supporting surface seen from above faces it too: its normal
  // lies in the cone around the prior "up". A camera mounted upside down (or a cloud stored with
  // y up) flips the prior, so the opposite cone is tried as well and the better-supported wins.
  Eigen::Vector3f a1, a2;
  std::size_t s1 = 0, s2 = 0;
  const bool ok1 = dominantNormal(cloud, prior, cos_max, a1, s1);
  const bool ok2 = dominantNormal(cloud, Eigen::Vector3f(-prior), cos_max, a2, s2);
  if (!ok1 && !ok2) return false;
  axis = (ok1 && (!ok2 || s1 >= s2)) ? a1 : a2;
  return true;
}

namespace
{

/// Heights along the axis of the points whose normals are parallel to it, and the densest
/// windows of them: deterministic plane candidates that make the result independent of the seed
/// (random samples only improve on them).
std::vector<float> heightPeaks(std::vector<float> h, float window, std::size_t max_peaks)
{
  std::vector<float> peaks;
  if (h.empty()) return peaks;
  std::sort(h.begin(), h.end());
  std::vector<uint8_t> used(h.size(), 0);
  for (std::size_t k = 0; k < max_peaks; ++k)
  {
    std::size_t best_i = 0, best_n = 0;
    std::size_t j = 0;
    for (std::size_t i = 0; i < h.size(); ++i)
    {
      if (used[i]) continue;
      j = std::max(j, i);
      while (j < h.size() && !used[j] && h[j] <= h[i] + window) ++j;
      if (j - i > best_n) best_n = j - i, best_i = i;
    }
    if (best_n < 3) break;
    double sum = 0;
    for (std::size_t i = best_i; i < best_i + best_n; ++i) sum += h[i], used[i] = 1;
    peaks.push_back(static_cast<float>(sum / best_n));
  }
  return peaks;
}

/// One plane among the points `valid` (indices with normals): height-histogram candidates, then
/// RANSAC with a clamped early stop, then two least-squares refits.
template <typename PointNT>
void searchPlane(const pcl::PointCloud<PointNT>& cloud, const std::vector<int>& valid, const Eigen::Vector3f& axis,
                 const PlaneParams& params, uint32_t seed, TablePlane& result)
{
  const float cos_eps = static_cast<float>(std::cos(params.angle_tolerance_deg * kDegToRad));
  const float w = static_cast<float>(params.normal_distance_weight);
  const float thr = static_cast<float>(params.distance_threshold);
  // PCL's normal-plane distance: w * angle(normal_p, plane normal) + (1 - w) * |euclidean distance|.
  auto isInlier = [&](const PointNT& p, const Eigen::Vector4f& m)
  {
    const float d = std::fabs(m[0] * p.x + m[1] * p.y + m[2] * p.z + m[3]);
    if ((1.f - w) * d >= thr) return false;
    const float c = std::fabs(m[0] * p.normal_x + m[1] * p.normal_y + m[2] * p.normal_z);
    return detail::normalPlaneInlier(c, d, w, thr);
  };

  // Score on a fixed subsample, count on all at the end.
  std::vector<int> sample;
  const std::size_t sstride = std::max<std::size_t>(1, valid.size() / 3000);
  for (std::size_t i = 0; i < valid.size(); i += sstride) sample.push_back(valid[i]);

  Eigen::Vector4f best_model = Eigen::Vector4f::Zero();
  std::size_t best_score = 0;
  auto score = [&](const Eigen::Vector4f& m)
  {
    std::size_t s = 0;
    for (int i : sample) s += isInlier(cloud[i], m);
    return s;
  };

  std::vector<float> heights;
  for (int i : sample)
  {
    const PointNT& p = cloud[i];
    if (std::fabs(axis.x() * p.normal_x + axis.y() * p.normal_y + axis.z() * p.normal_z) >= cos_eps)
      heights.push_back(axis.x() * p.x + axis.y() * p.y + axis.z() * p.z);
  }
  for (float h : heightPeaks(std::move(heights), thr, 3))
  {
    const Eigen::Vector4f m(axis.x(), axis.y(), axis.z(), -h);
    const std::size_t s = score(m);
    if (s > best_score) best_score = s, best_model = m;
  }

  std::mt19937 rng(seed);
  std::uniform_int_distribution<std::size_t> pick(0, valid.size() - 1);
  int needed = detail::ransacIterationsNeeded(static_cast<double>(best_score) / sample.size(), params.probability, 3,
                                              params.max_iterations);
  int it = 0;
  for (; it < needed; ++it)
  {
    const PointNT& a = cloud[valid[pick(rng)]];
    const PointNT& b = cloud[valid[pick(rng)]];
    const PointNT& c = cloud[valid[pick(rng)]];
    const Eigen::Vector3f pa(a.x, a.y, a.z), pb(b.x, b.y, b.z), pc(c.x, c.y, c.z);
    Eigen::Vector3f n = (pb - pa).cross(pc - pa);
    const float len = n.norm();
    if (len < 1e-9f) continue;
    n /= len;
    if (n.dot(axis) < 0) n = -n;
    if (n.dot(axis) < cos_eps)  // the model's normal must be parallel to the axis
      continue;
    const Eigen::Vector4f m(n[0], n[1], n[2], -n.dot(pa));
    const std::size_t s = score(m);
    if (s > best_score)
    {
      best_score = s;
      best_model = m;
      needed = detail::ransacIterationsNeeded(static_cast<double>(s) / sample.size(), params.probability, 3,
                                              params.max_iterations);
    }
  }
  result.iterations = it;
  if (best_score == 0)
  {
    result.reason = "no plane within " + std::to_string(params.angle_tolerance_deg) + " deg of the axis";
    return;
  }

  // Refit on the inliers (least squares), twice, keeping the axis constraint.
  Eigen::Vector4f model = best_model;
  std::vector<Eigen::Vector3f> pts;
  for (int round = 0; round < 2; ++round)
  {
    pts.clear();
    for (int i : valid)
      if (isInlier(cloud[i], model)) pts.emplace_back(cloud[i].x, cloud[i].y, cloud[i].z);
    Eigen::Vector4f refit;
    if (!fitPlane(pts, axis, refit) || refit.head<3>().dot(axis) < cos_eps) break;
    model = refit;
  }
  result.inliers.clear();
  for (int i : valid)
    if (isInlier(cloud[i], model)) result.inliers.push_back(i);
  result.coefficients = model;
  if (result.inliers.size() < static_cast<std::size_t>(params.min_inliers))
  {
    result.reason = "best plane has " + std::to_string(result.inliers.size()) + " inliers, need " +
                    std::to_string(params.min_inliers);
    result.inliers.clear();
    return;
  }
  result.found = true;
}

}  // namespace

template <typename PointNT>
std::vector<TablePlane> segmentTablePlanes(const pcl::PointCloud<PointNT>& cloud, const PlaneParams& params,
                                           int max_planes)
{
  validate(params);
  TablePlane first;
  Eigen::Vector3f axis(params.axis_x, params.axis_y, params.axis_z);
  axis.normalize();
  first.axis_source = "fixed";
  if (params.axis_mode == "auto")
  {
    Eigen::Vector3f est;
    if (estimateUpAxis(cloud, params, est))
    {
      axis = est;
      first.axis_source = "estimated";
    }
    else
      first.axis_source = "prior (no estimate)";
  }
  first.axis_used = axis;

  std::vector<int> valid;
  valid.reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (validNormalPoint(cloud[i])) valid.push_back(static_cast<int>(i));

  std::vector<TablePlane> planes;
  for (int k = 0; k < std::max(1, max_planes); ++k)
  {
    TablePlane t;
    t.axis_source = first.axis_source;
    t.axis_used = axis;
    if (valid.size() < static_cast<std::size_t>(std::max(3, params.min_inliers)))
    {
      t.reason = "too few points with normals (" + std::to_string(valid.size()) + ", need " +
                 std::to_string(params.min_inliers) + ")";
      if (k == 0) planes.push_back(t);
      break;
    }
    // Each further plane gets its own stream of the seed, so plane k does not depend on how many
    // samples the planes before it drew.
    searchPlane(cloud, valid, axis, params, static_cast<uint32_t>(params.seed) + 7919u * static_cast<uint32_t>(k), t);
    if (!t.found)
    {
      if (k == 0) planes.push_back(t);
      break;
    }
    // The next plane is searched among the points this one did not take.
    std::vector<int> rest;
    rest.reserve(valid.size());
    std::size_t j = 0;
    for (int i : valid)
    {
      while (j < t.inliers.size() && t.inliers[j] < i) ++j;
      if (j >= t.inliers.size() || t.inliers[j] != i) rest.push_back(i);
    }
    valid.swap(rest);
    planes.push_back(std::move(t));
  }
  return planes;
}

template <typename PointNT>
TablePlane segmentTablePlane(const pcl::PointCloud<PointNT>& cloud, const PlaneParams& params)
{
  return segmentTablePlanes(cloud, params, 1).front();
}

#define TABLETOP_INSTANTIATE(T)                                                                               \
  template TablePlane segmentTablePlane<T>(const pcl::PointCloud<T>&, const PlaneParams&);                    \
  template std::vector<TablePlane> segmentTablePlanes<T>(const pcl::PointCloud<T>&, const PlaneParams&, int); \
  template bool estimateUpAxis<T>(const pcl::PointCloud<T>&, const PlaneParams&, Eigen::Vector3f&);
TABLETOP_FOR_NORMAL_TYPES(TABLETOP_INSTANTIATE)
#undef TABLETOP_INSTANTIATE

}  // namespace tabletop
