/**
 * \file cloud_subscriber.h
 * \brief subscribeCloud(): the cloud input of a stage. In one nodelet manager it takes without a copy
 * both the CloudMessage of our own nodelets and the sensor_msgs/PointCloud2 of any other nodelet (a
 * camera driver's, as openni2_launch loads it); a serialized cloud (from another process, or from an
 * in-process publisher of some third C++ type) is read straight from roscpp's buffer into the typed
 * cloud (CloudMessage's deserializer).
 *
 * roscpp hands a message over without a copy only when the subscriber's C++ type is the publisher's.
 * The input starts as CloudMessage; when a cloud arrives serialized from a publisher in this same
 * process, the publisher's type is the other one, and the input switches to it (at most twice, so a
 * topic with publishers of both types, or of a third type, settles instead of switching on every
 * message; it then says so once). Which of the two an object handed over is, is told by
 * CloudMessage::isLive(), never guessed.
 */
#pragma once

#include <ros/node_handle.h>
#include <ros/subscriber.h>
#include <ros/transport_hints.h>
#include <tabletop_segmentation/cloud_message.h>

#include <boost/function.hpp>
#include <stdexcept>
#include <string>

#include "nodelets/pointcloud2_decoder.h"

namespace tabletop
{
using CloudCallback = boost::function<void(const CloudMessageConstPtr&)>;

/// \brief Subscribes \p callback to the cloud topic \p topic of \p nh (see the file comment).
ros::Subscriber subscribeCloud(ros::NodeHandle& nh, const std::string& topic, uint32_t queue_size,
                               const CloudCallback& callback, const ros::TransportHints& hints = ros::TransportHints());

/// \brief A PointCloud2 handed over in process, as a stage receives it: decoded into the typed cloud
/// exactly as one read from the wire (the same layouts and checks), or, when it cannot be, held as
/// it is (no copy) for the stage to report what is wrong with it.
CloudMessagePtr wrapPointCloud2(const boost::shared_ptr<const sensor_msgs::PointCloud2>& msg);

/// \brief The layout `~point_type` asks for (auto, xyz, xyzrgb, xyzi; default auto).
/// \throws std::invalid_argument naming the nodelet for anything else
inline LayoutRequest readLayoutParam(const ros::NodeHandle& pnh, const std::string& name)
{
  std::string text;
  pnh.param<std::string>("point_type", text, "auto");
  LayoutRequest layout;
  if (!parseLayoutRequest(text, layout))
    throw std::invalid_argument(name + ": ~point_type must be auto, xyz, xyzrgb or xyzi (got '" + text + "')");
  return layout;
}

}  // namespace tabletop
