/**
 * \file point_access.h
 * \brief Internal: color / intensity access that compiles for every supported point type,
 * and the explicit-instantiation lists.
 */
#pragma once

#include <pcl/point_types.h>
#include <pcl/type_traits.h>

#include <cmath>
#include <type_traits>

namespace tabletop
{
namespace detail
{

template <typename PointT>
constexpr bool hasColor()
{
  return pcl::traits::has_field<PointT, pcl::fields::rgb>::value;
}

template <typename PointT>
constexpr bool hasIntensity()
{
  return pcl::traits::has_field<PointT, pcl::fields::intensity>::value;
}

template <typename PointT>
inline bool finiteXYZ(const PointT& p)
{
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z);
}

/// Copies xyz and color / intensity (whatever both types have) from a to b.
template <typename A, typename B>
inline void copyPayload(const A& a, B& b)
{
  b.x = a.x;
  b.y = a.y;
  b.z = a.z;
  if constexpr (hasColor<A>() && hasColor<B>()) b.rgba = a.rgba;
  if constexpr (hasIntensity<A>() && hasIntensity<B>()) b.intensity = a.intensity;
}

}  // namespace detail
}  // namespace tabletop

#define TABLETOP_FOR_INPUT_TYPES(M) M(pcl::PointXYZ) M(pcl::PointXYZRGB) M(pcl::PointXYZI)
#define TABLETOP_FOR_NORMAL_TYPES(M) M(pcl::PointNormal) M(pcl::PointXYZRGBNormal) M(pcl::PointXYZINormal)
#define TABLETOP_FOR_ALL_TYPES(M) TABLETOP_FOR_INPUT_TYPES(M) TABLETOP_FOR_NORMAL_TYPES(M)
