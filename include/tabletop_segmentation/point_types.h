/**
 * \file point_types.h
 * \brief The point types the core supports and the normal-carrying type each one gains.
 */
#pragma once

#include <pcl/point_types.h>

#include <string>

namespace tabletop
{

/// \brief Input layouts: XYZ, XYZ + color (rgb or rgba field), XYZ + intensity.
enum class PointLayout
{
  XYZ,
  XYZRGB,
  XYZI
};

/// \brief "xyz", "xyzrgb", "xyzi".
std::string toString(PointLayout l);

/// \brief Picks the layout from a cloud's field names ("x","y","z" required; "rgb"/"rgba" gives
/// XYZRGB, "intensity" gives XYZI, color wins if both). Returns false when x, y or z is missing.
bool layoutFromFields(const std::string& comma_separated_fields, PointLayout& out);

/// \brief The PCL type of a layout.
template <PointLayout L>
struct LayoutType;
template <>
struct LayoutType<PointLayout::XYZ>
{
  using type = pcl::PointXYZ;
};
template <>
struct LayoutType<PointLayout::XYZRGB>
{
  using type = pcl::PointXYZRGB;
};
template <>
struct LayoutType<PointLayout::XYZI>
{
  using type = pcl::PointXYZI;
};

/// \brief The type a stage that needs normals turns PointT into.
template <typename PointT>
struct WithNormal;
template <>
struct WithNormal<pcl::PointXYZ>
{
  using type = pcl::PointNormal;
};
template <>
struct WithNormal<pcl::PointXYZRGB>
{
  using type = pcl::PointXYZRGBNormal;
};
template <>
struct WithNormal<pcl::PointXYZI>
{
  using type = pcl::PointXYZINormal;
};
// Normal types map to themselves, so later stages can be written once for both.
template <>
struct WithNormal<pcl::PointNormal>
{
  using type = pcl::PointNormal;
};
template <>
struct WithNormal<pcl::PointXYZRGBNormal>
{
  using type = pcl::PointXYZRGBNormal;
};
template <>
struct WithNormal<pcl::PointXYZINormal>
{
  using type = pcl::PointXYZINormal;
};

}  // namespace tabletop
