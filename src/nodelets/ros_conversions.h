/**
 * \file ros_conversions.h
 * \brief The core's results as ROS messages (table, polygon, objects, label cloud, markers) and back.
 */
#pragma once

#include <geometry_msgs/Point.h>
#include <geometry_msgs/PolygonStamped.h>
#include <geometry_msgs/Pose.h>
#include <ros/ros.h>
#include <std_msgs/Header.h>
#include <tabletop_segmentation/ObjectArray.h>
#include <tabletop_segmentation/Table.h>
#include <tabletop_segmentation/cloud_message.h>
#include <tabletop_segmentation/stages.h>
#include <visualization_msgs/MarkerArray.h>

#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace tabletop
{

/// \brief A pose / point message of the core's Eigen types.
geometry_msgs::Pose toPose(const Eigen::Isometry3f& t);
geometry_msgs::Point toPoint(const Eigen::Vector3f& v);

/// \brief Table message from the plane (and, when valid, the hull). inlier_count = plane.inliers.size(),
/// or `inlier_count` when that is >= 0 (stages that got the plane as a message have no inlier list).
tabletop_segmentation::Table toTableMessage(const std_msgs::Header& header, const TablePlane& plane,
                                            const TableHull& hull, long inlier_count = -1);

/// \brief Plane and hull back from a Table message (plane.inliers stays empty).
void fromTableMessage(const tabletop_segmentation::Table& msg, TablePlane& plane, TableHull& hull);

/// \brief The hull's vertices as a polygon with `header` (no points when the hull is invalid).
geometry_msgs::PolygonStampedPtr toPolygonMessage(const std_msgs::Header& header, const TableHull& hull);

/// \brief The status of a result without a table in TabletopPipeline's words, so that the chain's
/// last stage says what the composite says for the same input: "empty input", "no valid points"
/// (no point reached the plane stage: all NaN, or cropped away), else "no table: <the plane stage's
/// reason>".
std::string noTableStatus(const std::string& plane_reason, bool input_empty);

/// \brief Object message; indices as given (into the cloud the labels refer to).
tabletop_segmentation::Object toObjectMessage(const std_msgs::Header& header, const ObjectInfo& object);

/// \brief The PointCloud2 of `points` with a uint32 "label" field appended (labels.size() must be
/// points' size, else labels are 0).
sensor_msgs::PointCloud2Ptr makeLabelCloud(const CloudMessage& points, const std::vector<uint32_t>& labels);

/// \brief RViz markers for the objects (box + text) and the table outline (namespace "table"), the
/// other surfaces' outlines in namespaces "surface_1", "surface_2", ...; starts with DELETEALL.
visualization_msgs::MarkerArray makeMarkers(const std_msgs::Header& header, const std::vector<ObjectInfo>& objects,
                                            const TableHull& hull, const std::vector<TableHull>* more_hulls = nullptr);

}  // namespace tabletop
