/**
 * \file ransac_iterations.h
 * \brief RANSAC's estimate of the iterations still needed, clamped in floating point before the
 * cast (a model with almost no inliers asks for more iterations than an int holds).
 */
#pragma once

#include <algorithm>
#include <cmath>

namespace tabletop
{
namespace detail
{

/// \brief Iterations needed so that, with the given probability, at least one sample of
/// sample_size points is all inliers, when inlier_ratio of the points are inliers; in
/// [1, max_iterations]. A ratio of 0 (or NaN) gives max_iterations.
inline int ransacIterationsNeeded(double inlier_ratio, double probability, int sample_size, int max_iterations)
{
  max_iterations = std::max(1, max_iterations);
  if (!(inlier_ratio > 0.0)) return max_iterations;
  const double p_all = std::pow(std::min(1.0, inlier_ratio), static_cast<double>(sample_size));
  if (p_all >= 1.0 - 1e-12) return 1;
  const double log_miss = std::log1p(-p_all);  // < 0, tiny in magnitude when p_all is
  if (!(log_miss < 0.0)) return max_iterations;
  const double needed = std::ceil(std::log1p(-probability) / log_miss);
  if (!(needed < static_cast<double>(max_iterations)))  // also NaN / inf
    return max_iterations;
  return std::max(1, static_cast<int>(needed));
}

}  // namespace detail
}  // namespace tabletop
