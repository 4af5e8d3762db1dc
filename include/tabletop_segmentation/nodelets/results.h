/**
 * \file results.h
 * \brief Core results <-> ROS messages, and the final outputs that the clusters stage and the
 * composite nodelet both publish (one implementation for both).
 */
#pragma once

#include <tabletop_segmentation/ObjectArray.h>
#include <tabletop_segmentation/Table.h>
#include <tabletop_segmentation/nodelets/cloud.h>
#include <tabletop_segmentation/nodelets/planning_outputs.h>
#include <tabletop_segmentation/stages.h>

#include <geometry_msgs/PolygonStamped.h>
#include <ros/ros.h>
#include <std_msgs/Header.h>
#include <visualization_msgs/MarkerArray.h>

#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace tabletop
{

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

/// \brief The final outputs: ~objects, ~biggest, ~labels, ~centroids, ~biggest_centroid, ~markers.
struct FinalOutputs
{
  ros::Publisher objects;           ///< tabletop_segmentation/ObjectArray
  ros::Publisher biggest;           ///< CloudMessage: points of the largest object
  ros::Publisher labels;            ///< sensor_msgs/PointCloud2: the points with a uint32 "label" field
  ros::Publisher centroids;         ///< geometry_msgs/PoseArray: centroid + box orientation per object
  ros::Publisher biggest_centroid;  ///< geometry_msgs/PointStamped (NaN when there is no object)
  ros::Publisher markers;           ///< visualization_msgs/MarkerArray: boxes, labels, table outline

  /// Ids, primitives, meshes, label image (the composite's and the chain's last step's; null: none).
  std::shared_ptr<PlanningOutputs> planning;
  /// Called with every ObjectArray published (the composite's ~segment service waits on it).
  std::function<void(const tabletop_segmentation::ObjectArrayConstPtr&)> on_result;

  /// \brief Publishes all six for one frame. `points` is the cloud that `labels` (one per point,
  /// 0 = none) and the objects' indices refer to; it may be null (then: empty clouds). Always
  /// publishes, also when there is no table or no object. `given`: what the list's primitives, track
  /// and mesh steps made (into the ObjectArray as they are).
  template <typename PointT>
  void publish(const std_msgs::Header& header, const CloudConstPtr<PointT>& points, const std::vector<uint32_t>& labels,
               const std::vector<ObjectInfo>& objects, const TablePlane& plane, const TableHull& hull,
               const std::string& status, long inlier_count = -1, const StepResults& given = StepResults()) const;

  /// \brief Empty result for a frame whose input was unusable.
  void publishEmpty(const std_msgs::Header& header, const std::string& status) const;

private:
  void publishCommon(const std_msgs::Header& header, const std::vector<ObjectInfo>& objects, const TablePlane& plane,
                     const TableHull& hull, const std::string& status, long inlier_count,
                     const std::function<void(tabletop_segmentation::ObjectArray&)>& decorate) const;
};

/// \brief The PointCloud2 of `points` with a uint32 "label" field appended (labels.size() must be
/// points' size, else labels are 0).
sensor_msgs::PointCloud2Ptr makeLabelCloud(const CloudMessage& points, const std::vector<uint32_t>& labels);

/// \brief RViz markers for the objects (box + text) and the table outline; starts with DELETEALL.
visualization_msgs::MarkerArray makeMarkers(const std_msgs::Header& header, const std::vector<ObjectInfo>& objects,
                                            const TableHull& hull);

}  // namespace tabletop
