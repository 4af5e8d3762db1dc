/**
 * \file viewpoint_source.h
 * \brief ViewpointSource: a stage's `~viewpoint_frame`, the sensor origin its normals face, from tf2.
 */
#pragma once

#include <diagnostic_updater/DiagnosticStatusWrapper.h>
#include <ros/ros.h>
#include <tabletop_segmentation/cloud_message.h>

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>

#include "nodelets/transform_gate.h"

namespace tabletop
{

/// \brief `~viewpoint_frame`: the sensor origin a stage orients normals towards, from tf2.
///
/// A cloud keeps its viewpoint (pcl's sensor_origin_) only inside one process: a PointCloud2 has no
/// such field, so a cloud that was moved into e.g. base_link and then sent over the wire arrives
/// with its viewpoint at base_link's origin, and normals turn away from the camera. With
/// `~viewpoint_frame` set (e.g. the camera's optical frame) apply() sets the cloud's sensor origin
/// to the origin (and orientation) of that frame expressed in the cloud's frame at the cloud's
/// stamp, with TransformGate's wait (`~tf_timeout`, wall seconds, not blocking; `~tf_cache_time`; frames
/// answered in order). Without a transform the frame is dropped: counted, one warning at most every
/// 5 s naming the frames and the stamp. Empty (the default): clouds pass unchanged, i.e. the
/// viewpoint is the cloud's own sensor origin (its frame's origin when it came over the wire).
/// Setting the viewpoint costs one copy of the cloud (the received one is shared and const).
class ViewpointSource
{
public:
  /// \brief Reads ~viewpoint_frame, ~tf_timeout, ~tf_cache_time from `pnh`; when a frame is set,
  /// listens to tf with `tf` (the nodelet's other gate's) or a listener of its own.
  /// \throws std::invalid_argument for an out-of-range ~tf_timeout or ~tf_cache_time
  void init(const ros::NodeHandle& nh, const ros::NodeHandle& pnh, const std::string& name,
            std::shared_ptr<TfListener> tf = nullptr);

  /// \brief The viewpoint frame ("" = none: apply() passes clouds through).
  const std::string& frame() const { return frame_; }

  /// \brief Gives `deliver`, once per frame and in order, the cloud with its viewpoint set (a copy),
  /// the same message when no viewpoint frame is set or the cloud cannot be read (the stage then
  /// reports it as bad input), or null: dropped.
  void apply(const CloudMessageConstPtr& msg, const LayoutRequest& layout, TransformGate::Deliver deliver);

  /// \brief apply() for a stage's own frame thread (the Step's input queue), which handles its
  /// frames one at a time: waits (on a future, no polling) for the answer and returns it.
  CloudMessageConstPtr applyAndWait(const CloudMessageConstPtr& msg, const LayoutRequest& layout);

  /// \brief Forgets the frames still waiting (see TransformGate::stop()).
  void stop() { gate_.stop(); }

  /// \brief Diagnostics task: viewpoint frame, frames given the viewpoint, frames dropped.
  void report(diagnostic_updater::DiagnosticStatusWrapper& stat);

  /// \brief Counters (for tests and diagnostics).
  uint64_t setCount() const;
  uint64_t droppedCount() const;

private:
  std::string name_, frame_;
  TransformGate gate_;
  mutable std::mutex mutex_;
  uint64_t set_ = 0, dropped_ = 0, dropped_at_last_report_ = 0;
  std::string last_drop_;
};

}  // namespace tabletop
