/**
 * \file primitives.h
 * \brief Collision shapes for planning: per object the box or upright cylinder that fits its
 * points better, and the table as a thin box. ROS-free (the nodelets turn them into
 * shape_msgs/SolidPrimitive + pose).
 */
#pragma once

#include <tabletop_segmentation/stages.h>

#include <Eigen/Geometry>
#include <vector>

namespace tabletop
{

/// \brief One fitted solid. Frame: the cloud's; z of pose = the table normal (up).
struct Primitive
{
  enum class Type
  {
    None,  ///< nothing fitted (an object without points, or no table)
    Box,
    Cylinder
  };
  Type type = Type::None;
  Eigen::Isometry3f pose = Eigen::Isometry3f::Identity();  ///< center of the solid
  /// meters; box: size along pose's x y z; cylinder: diameter, diameter, height (axis = pose's z)
  Eigen::Vector3f dimensions = Eigen::Vector3f::Zero();
  float residual = 0.f;           ///< RMS distance (m) of the object's outline to the chosen solid's side
  float box_residual = 0.f;       ///< the same for the box hypothesis
  float cylinder_residual = 0.f;  ///< the same for the cylinder hypothesis

  /// \brief "box", "cylinder" or "none".
  const char* typeName() const;
};

/// \brief Parameters of fitPrimitives().
struct PrimitiveParams
{
  float outline_spacing = 0.002f;  ///< meters between samples of the outline the residuals are taken over
  /// fraction of the points left out at each end of the box's extents and of the height (range noise)
  float trim = 0.01f;
  float table_thickness = 0.02f;  ///< meters, thickness of the table's box (its top on the plane)
};

/// \brief Box or cylinder per object, whichever has the smaller residual. Both stand along the
/// table normal (object.box_pose's z), from the table (or the object's lowest points, when it
/// stands higher) to its top (trimmed). In the table plane, the box is the rectangle of least area
/// over the trimmed extents of the points, the cylinder the least-squares circle of their outline
/// (2D convex hull); the residuals are the RMS distances of that outline to each. One entry per
/// object, in order.
template <typename PointT>
std::vector<Primitive> fitPrimitives(const pcl::PointCloud<PointT>& input, const std::vector<ObjectInfo>& objects,
                                     const PrimitiveParams& params = PrimitiveParams());

/// \brief The table as a box: the hull's extent in x and y, params.table_thickness thick, its top
/// face on the plane (pose = hull.pose moved down by half the thickness). Type None without a hull.
Primitive tablePrimitive(const TableHull& hull, const PrimitiveParams& params = PrimitiveParams());

}  // namespace tabletop
