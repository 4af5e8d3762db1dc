/**
 * \file eigen3.h
 * \brief Internal: the smallest eigenvalue of a symmetric positive semi-definite 3x3 matrix and its
 * eigenvector, without trigonometry.
 *
 * The smallest root of the characteristic polynomial p(l) = l^3 - c2 l^2 + c1 l - c0 is found by
 * Newton's method from l = 0: below its smallest root p is increasing and concave, so the iterates
 * rise monotonically to it, in two or three steps for the covariance of a surface patch (the root is
 * near c0 / c1). The eigenvector is the longest cross product of two rows of A - l I. When the two
 * smallest roots (nearly) coincide, Newton's method slows down and that cross product vanishes; those
 * matrices go to pcl::eigen33 (closed form with atan2, cos and sin), whose transcendental calls
 * the fast path avoids for the common case.
 */
#pragma once

#include <pcl/common/eigen.h>

#include <Eigen/Core>
#include <cmath>

namespace tabletop
{
namespace detail
{

/// Smallest eigenvalue of the symmetric matrix m (positive semi-definite) and a unit eigenvector.
inline void smallestEigen(const Eigen::Matrix3f& m, float& value, Eigen::Vector3f& vector)
{
  const float scale = m.cwiseAbs().maxCoeff();
  if (!(scale > 0.f) || !std::isfinite(scale))
  {
    pcl::eigen33(m, value, vector);
    return;
  }
  const Eigen::Matrix3d a = (m / scale).cast<double>();
  const double a00 = a(0, 0), a01 = a(0, 1), a02 = a(0, 2), a11 = a(1, 1), a12 = a(1, 2), a22 = a(2, 2);
  const double c2 = a00 + a11 + a22;
  const double c1 = a00 * a11 + a00 * a22 + a11 * a22 - a01 * a01 - a02 * a02 - a12 * a12;
  const double c0 = a00 * a11 * a22 + 2.0 * a01 * a02 * a12 - a00 * a12 * a12 - a11 * a02 * a02 - a22 * a01 * a01;
  double l = 0.0;
  bool converged = false;
  for (int it = 0; it < 12; ++it)
  {
    const double p = ((l - c2) * l + c1) * l - c0;
    const double dp = (3.0 * l - 2.0 * c2) * l + c1;
    if (!(dp > 1e-12)) break;
    const double step = p / dp;
    l -= step;
    if (std::abs(step) <= 1e-12 * c2)
    {
      converged = true;
      break;
    }
  }
  if (converged)
  {
    const Eigen::Vector3d r0(a00 - l, a01, a02), r1(a01, a11 - l, a12), r2(a02, a12, a22 - l);
    const Eigen::Vector3d x01 = r0.cross(r1), x02 = r0.cross(r2), x12 = r1.cross(r2);
    const double n01 = x01.squaredNorm(), n02 = x02.squaredNorm(), n12 = x12.squaredNorm();
    const Eigen::Vector3d& best = n01 >= n02 ? (n01 >= n12 ? x01 : x12) : (n02 >= n12 ? x02 : x12);
    const double nb = std::max(n01, std::max(n02, n12));
    // The rows span a plane only when the smallest root is simple; well away from zero here.
    if (nb > 1e-8 * c2 * c2 * c2 * c2)
    {
      vector = (best / std::sqrt(nb)).cast<float>();
      value = static_cast<float>(l * scale);
      return;
    }
  }
  pcl::eigen33(m, value, vector);
}

}  // namespace detail
}  // namespace tabletop
