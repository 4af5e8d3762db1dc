#include <tabletop_segmentation/stages.h>

#include "plane_distance.h"
#include "point_access.h"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <random>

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
  if (pts.size() < 3)
    return false;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : pts)
    mean += p.cast<double>();
  mean /= static_cast<double>(pts.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : pts)
  {
    const Eigen::Vector3d d = p.cast<double>() - mean;
    cov += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  if (es.info() != Eigen::Success)
    return false;
  Eigen::Vector3d n = es.eigenvectors().col(0);
  if (n.cast<float>().dot(up) < 0)
    n = -n;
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
    if (!validNormalPoint(p))
      continue;
    const Eigen::Vector3f n(p.normal_x, p.normal_y, p.normal_z);
    if (n.dot(prior) >= cos_max)
      cand.push_back(n);
  }
  if (cand.size() < 10)
    return false;
  // The seed with most neighbours within 8 degrees, then mean shift.
  const float cos_win = static_cast<float>(std::cos(8.0 * kDegToRad));
  const std::size_t seed_stride = std::max<std::size_t>(1, cand.size() / 60);
  std::size_t best = 0, best_count = 0;
  for (std::size_t s = 0; s < cand.size(); s += seed_stride)
  {
    std::size_t c = 0;
    for (const auto& n : cand)
      c += n.dot(cand[s]) >= cos_win;
    if (c > best_count)
      best_count = c, best = s;
  }
  Eigen::Vector3f a = cand[best];
  for (int it = 0; it < 5; ++it)
  {
    Eigen::Vector3f sum = Eigen::Vector3f::Zero();
    for (const auto& n : cand)
      if (n.dot(a) >= cos_win)
        sum += n;
    if (sum.norm() < 1e-6f)
      break;
    a = sum.normalized();
  }
  support = 0;
  for (const auto& n : cand)
    support += n.dot(a) >= cos_win;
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
  if (!ok1 && !ok2)
    return false;
  axis = (ok1 && (!ok2 || s1 >= s2)) ? a1 : a2;
  return true;
}

template <typename PointNT>
TablePlane segmentTablePlane(const pcl::PointCloud<PointNT>& cloud, const PlaneParams& params)
{
  validate(params);
  TablePlane result;
  Eigen::Vector3f axis(params.axis_x, params.axis_y, params.axis_z);
  axis.normalize();
  result.axis_source = "fixed";
  if (params.axis_mode == "auto")
  {
    Eigen::Vector3f est;
    if (estimateUpAxis(cloud, params, est))
    {
      axis = est;
      result.axis_source = "estimated";
    }
    else
      result.axis_source = "prior (no estimate)";
  }
  result.axis_used = axis;

  std::vector<int> valid;
  valid.reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (validNormalPoint(cloud[i]))
      valid.push_back(static_cast<int>(i));
  if (valid.size() < static_cast<std::size_t>(std::max(3, params.min_inliers)))
  {
    result.reason = "too few points with normals (" + std::to_string(valid.size()) + ", need " +
                    std::to_string(params.min_inliers) + ")";
    return result;
  }

  const float cos_eps = static_cast<float>(std::cos(params.angle_tolerance_deg * kDegToRad));
  const float w = static_cast<float>(params.normal_distance_weight);
  const float thr = static_cast<float>(params.distance_threshold);
  // PCL's normal-plane distance: w * angle(normal_p, plane normal) + (1 - w) * |euclidean distance|.
  auto isInlier = [&](const PointNT& p, const Eigen::Vector4f& m) {
    const float d = std::fabs(m[0] * p.x + m[1] * p.y + m[2] * p.z + m[3]);
    if ((1.f - w) * d >= thr)
      return false;
    const float c = std::fabs(m[0] * p.normal_x + m[1] * p.normal_y + m[2] * p.normal_z);
    return detail::normalPlaneInlier(c, d, w, thr);
  };

  // Score on a fixed subsample, count on all at the end.
  std::vector<int> sample;
  const std::size_t sstride = std::max<std::size_t>(1, valid.size() / 3000);
  for (std::size_t i = 0; i < valid.size(); i += sstride)
    sample.push_back(valid[i]);

  std::mt19937 rng(static_cast<uint32_t>(params.seed));
  std::uniform_int_distribution<std::size_t> pick(0, valid.size() - 1);
  Eigen::Vector4f best_model = Eigen::Vector4f::Zero();
  std::size_t best_score = 0;
  const double log_fail = std::log(1.0 - params.probability);
  int needed = params.max_iterations;
  int it = 0;
  for (; it < std::min(needed, params.max_iterations); ++it)
  {
    const PointNT& a = cloud[valid[pick(rng)]];
    const PointNT& b = cloud[valid[pick(rng)]];
    const PointNT& c = cloud[valid[pick(rng)]];
    const Eigen::Vector3f pa(a.x, a.y, a.z), pb(b.x, b.y, b.z), pc(c.x, c.y, c.z);
    Eigen::Vector3f n = (pb - pa).cross(pc - pa);
    const float len = n.norm();
    if (len < 1e-9f)
      continue;
    n /= len;
    if (n.dot(axis) < 0)
      n = -n;
    if (n.dot(axis) < cos_eps)  // the model's normal must be parallel to the axis
      continue;
    const Eigen::Vector4f m(n[0], n[1], n[2], -n.dot(pa));
    std::size_t score = 0;
    for (int i : sample)
      score += isInlier(cloud[i], m);
    if (score > best_score)
    {
      best_score = score;
      best_model = m;
      const double ratio = static_cast<double>(score) / sample.size();
      const double p_all = std::pow(ratio, 3.0);
      if (p_all > 0.999999)
        needed = it + 1;
      else if (p_all > 0)
        needed = static_cast<int>(std::ceil(log_fail / std::log(1.0 - p_all)));
    }
  }
  result.iterations = it;
  if (best_score == 0)
  {
    result.reason = "no plane within " + std::to_string(params.angle_tolerance_deg) + " deg of the axis";
    return result;
  }

  // Refit on the inliers (least squares), twice, keeping the axis constraint.
  Eigen::Vector4f model = best_model;
  std::vector<Eigen::Vector3f> pts;
  for (int round = 0; round < 2; ++round)
  {
    pts.clear();
    for (int i : valid)
      if (isInlier(cloud[i], model))
        pts.emplace_back(cloud[i].x, cloud[i].y, cloud[i].z);
    Eigen::Vector4f refit;
    if (!fitPlane(pts, axis, refit) || refit.head<3>().dot(axis) < cos_eps)
      break;
    model = refit;
  }
  result.inliers.clear();
  for (int i : valid)
    if (isInlier(cloud[i], model))
      result.inliers.push_back(i);
  result.coefficients = model;
  if (result.inliers.size() < static_cast<std::size_t>(params.min_inliers))
  {
    result.reason = "best plane has " + std::to_string(result.inliers.size()) + " inliers, need " +
                    std::to_string(params.min_inliers);
    result.inliers.clear();
    return result;
  }
  result.found = true;
  return result;
}

#define TABLETOP_INSTANTIATE(T)                                                                         \
  template TablePlane segmentTablePlane<T>(const pcl::PointCloud<T>&, const PlaneParams&);             \
  template bool estimateUpAxis<T>(const pcl::PointCloud<T>&, const PlaneParams&, Eigen::Vector3f&);
TABLETOP_FOR_NORMAL_TYPES(TABLETOP_INSTANTIATE)
#undef TABLETOP_INSTANTIATE

}  // namespace tabletop
