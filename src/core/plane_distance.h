/**
 * \file plane_distance.h
 * \brief The inlier test of PCL's SACMODEL_NORMAL_PARALLEL_PLANE distance, w * angle + (1 - w) * |d|
 * < threshold, with the acos only where the answer is close.
 */
#pragma once

#include <algorithm>
#include <cmath>

namespace tabletop
{
namespace detail
{

/// \brief The straight definition: c = |cos| of the angle between the point's normal and the plane's
/// normal, d = |distance| to the plane, w = normal distance weight.
inline bool normalPlaneInlierExact(float c, float d, float w, float thr)
{
  if ((1.f - w) * d >= thr) return false;
  c = std::min(1.f, c);
  const float ang = std::acos(c);
  return w * ang + (1.f - w) * d < thr;
}

/// \brief Same answer as normalPlaneInlierExact (test_stages checks it on the boundary too), without
/// the acos for most points: the angle must be below a = (thr - (1 - w) d) / w, and for a < 0.5
/// 1 - a^2/2 <= cos a <= 1 - a^2/2 + a^4/24 decides every c farther than 1e-5 from those bounds
/// (float rounding is far below that margin for w >= 0.01; smaller weights take the exact path).
inline bool normalPlaneInlier(float c, float d, float w, float thr)
{
  if ((1.f - w) * d >= thr) return false;
  if (w >= 0.01f)
  {
    const float a = (thr - (1.f - w) * d) / w;
    if (a < 0.5f)
    {
      const float a2 = a * a;
      const float lo = 1.f - 0.5f * a2;
      const float hi = lo + a2 * a2 * (1.f / 24.f);
      constexpr float kBand = 1e-5f;
      if (c > hi + kBand) return true;
      if (c < lo - kBand) return false;
    }
  }
  return normalPlaneInlierExact(c, d, w, thr);
}

}  // namespace detail
}  // namespace tabletop
