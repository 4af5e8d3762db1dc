/**
 * \file geometry2d.h
 * \brief Internal 2D helpers: convex hull, polygon centroid, minimum-area rectangle, plane basis.
 */
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

namespace tabletop
{
namespace detail
{

/// Orthonormal u, v with u x v = n (n unit).
void planeBasis(const Eigen::Vector3f& n, Eigen::Vector3f& u, Eigen::Vector3f& v);

/// Convex hull (Andrew's monotone chain), counter-clockwise, no collinear points. Input is copied.
std::vector<Eigen::Vector2f> convexHull2d(std::vector<Eigen::Vector2f> pts);

/// Area centroid of a simple polygon (falls back to the vertex mean for zero area).
Eigen::Vector2f polygonCentroid(const std::vector<Eigen::Vector2f>& poly);

/// Minimum-area enclosing rectangle of a convex CCW polygon: center, unit direction of its
/// longer side (x), and its size (x >= y).
void minAreaRect(const std::vector<Eigen::Vector2f>& hull, Eigen::Vector2f& center, Eigen::Vector2f& xdir,
                 Eigen::Vector2f& size);

/// True if q is inside or on the convex CCW polygon.
bool insideConvex(const std::vector<Eigen::Vector2f>& poly, const Eigen::Vector2f& q);

}  // namespace detail
}  // namespace tabletop
