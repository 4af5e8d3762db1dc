/**
 * \file step_extra_outputs.h
 * \brief What the Step nodelet publishes besides its frame: the plane step's ~inliers, ~model and
 * ~table, the hull step's ~polygon and ~table, the prism step's ~indices (the fixed-stage nodelets'
 * outputs, for the tools that read them); and the shared-pointer bridges of its frames.
 */
#pragma once

#include <geometry_msgs/PolygonStamped.h>
#include <pcl_msgs/ModelCoefficients.h>
#include <pcl_msgs/PointIndices.h>
#include <ros/ros.h>
#include <std_msgs/Header.h>
#include <tabletop_segmentation/Table.h>
#include <tabletop_segmentation/cloud_message.h>
#include <tabletop_segmentation/steps.h>

#include <boost/make_shared.hpp>
#include <boost/shared_ptr.hpp>
#include <memory>
#include <type_traits>

#include "nodelets/ros_conversions.h"

namespace tabletop
{

namespace step_detail
{

/// A std::shared_ptr as the boost::shared_ptr a CloudMessage holds, sharing ownership (no copy).
template <typename T>
boost::shared_ptr<const T> toBoost(const std::shared_ptr<const T>& p)
{
  return p ? boost::shared_ptr<const T>(p.get(), [p](const T*) {}) : boost::shared_ptr<const T>();
}

template <typename T>
std::shared_ptr<const T> toStd(const boost::shared_ptr<const T>& p)
{
  return p ? std::shared_ptr<const T>(p.get(), [p](const T*) {}) : std::shared_ptr<const T>();
}

template <typename PointT>
constexpr PointLayout layoutOf()
{
  if constexpr (std::is_same_v<PointT, pcl::PointXYZRGB>)
    return PointLayout::XYZRGB;
  else if constexpr (std::is_same_v<PointT, pcl::PointXYZI>)
    return PointLayout::XYZI;
  else
    return PointLayout::XYZ;
}

}  // namespace step_detail

/// \brief The extra outputs of one step (advertised by the nodelet for its step type).
struct StepExtraOutputs
{
  ros::Publisher inliers_pub, model_pub, table_pub, polygon_pub, indices_pub;

  template <typename PointT>
  void publish(StepType type, const Frame<PointT>& f, const std_msgs::Header& header)
  {
    if (type == StepType::Plane)
    {
      const TablePlane plane = f.plane ? *f.plane : TablePlane();
      if (inliers_pub.getNumSubscribers() > 0)
      {
        auto indices = boost::make_shared<pcl_msgs::PointIndices>();
        indices->header = header;
        indices->indices.assign(plane.inliers.begin(), plane.inliers.end());
        inliers_pub.publish(indices);
      }
      auto model = boost::make_shared<pcl_msgs::ModelCoefficients>();
      model->header = header;
      if (plane.found) model->values.assign(plane.coefficients.data(), plane.coefficients.data() + 4);
      model_pub.publish(model);
      table_pub.publish(boost::make_shared<tabletop_segmentation::Table>(toTableMessage(header, plane, TableHull())));
    }
    else if (type == StepType::Hull)
    {
      const TablePlane plane = f.plane ? *f.plane : TablePlane();
      const TableHull hull = f.hull ? *f.hull : TableHull();
      polygon_pub.publish(toPolygonMessage(header, hull));
      table_pub.publish(boost::make_shared<tabletop_segmentation::Table>(toTableMessage(header, plane, hull)));
    }
    else if (type == StepType::Prism)
    {
      auto indices = boost::make_shared<pcl_msgs::PointIndices>();
      indices->header = header;
      if (f.selection) indices->indices.assign(f.selection->begin(), f.selection->end());
      indices_pub.publish(indices);
    }
  }
};

}  // namespace tabletop
