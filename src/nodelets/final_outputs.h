/**
 * \file final_outputs.h
 * \brief FinalOutputs: the outputs that the chain's last stage and the composite both publish (one
 * implementation for both).
 */
#pragma once

#include <ros/ros.h>
#include <std_msgs/Header.h>
#include <tabletop_segmentation/ObjectArray.h>
#include <tabletop_segmentation/cloud_message.h>
#include <tabletop_segmentation/stages.h>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "nodelets/planning_outputs.h"
#include "nodelets/ros_conversions.h"

namespace tabletop
{

/// \brief The surfaces after the table (plane max_surfaces > 1): entry k is surface k + 1. Null: none.
struct MoreSurfaces
{
  const std::vector<TablePlane>* planes = nullptr;
  const std::vector<TableHull>* hulls = nullptr;  ///< null or shorter: no hull for the rest
};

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
  /// publishes, also when there is no table or no object. `more`: the other surfaces, after the
  /// table in ObjectArray.surfaces and as marker namespaces surface_1, surface_2, ...; `given`: what
  /// the list's primitives, track and mesh steps made (into the ObjectArray as they are).
  template <typename PointT>
  void publish(const std_msgs::Header& header, const CloudConstPtr<PointT>& points, const std::vector<uint32_t>& labels,
               const std::vector<ObjectInfo>& objects, const TablePlane& plane, const TableHull& hull,
               const std::string& status, long inlier_count = -1, const MoreSurfaces& more = {},
               const StepResults& given = StepResults()) const;

  /// \brief Empty result for a frame whose input was unusable.
  void publishEmpty(const std_msgs::Header& header, const std::string& status) const;

private:
  void publishCommon(const std_msgs::Header& header, const std::vector<ObjectInfo>& objects, const TablePlane& plane,
                     const TableHull& hull, const std::string& status, long inlier_count, const MoreSurfaces& more,
                     const std::function<void(tabletop_segmentation::ObjectArray&)>& decorate) const;
};

}  // namespace tabletop
