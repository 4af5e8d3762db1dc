/**
 * \file transform_gate.h
 * \brief TransformGate: brings incoming clouds into a target frame with tf2, for any nodelet.
 *
 * A nodelet listens to tf with one TfListener (tf_listener.h): a tf2_ros::Buffer filled from /tf and
 * /tf_static on the listener's own thread, as tf2_ros::TransformListener would, that also keeps the
 * old time line's transforms for a while after a jump back. A gate makes one, or shares the one of
 * another gate of the same nodelet (the composite's ~target_frame and ~viewpoint_frame).
 *
 * Parameters (read by init() from the nodelet's private namespace):
 *  - `~target_frame` (string, default: the given default, usually "" = leave clouds in their own frame)
 *  - `~tf_timeout` (double, wall seconds, default 0.3, 0 .. 10): longest wait for a transform
 *  - `~tf_cache_time` (double, seconds, default 30, 1 .. 3600): history the buffer keeps
 *
 * The wait does not block: apply() and wait() register a transformable request with tf2
 * (BufferCore::addTransformableRequest, what tf2_ros::MessageFilter is built on) and return. A frame
 * is answered when tf2 reports its transform or when ~tf_timeout (wall time, from the frame's arrival)
 * is over, whichever comes first; the answers are given in the order the frames came, on the nodelet's
 * callback queue (or at once, in the caller, when the transform is there and no earlier frame waits).
 * Every frame in gets one answer: the cloud in the target frame, or null (dropped: counted, one
 * warning at most every 5 s naming the gate, the frames, the stamp and tf's reason).
 *
 * Clock jumps: the listener clears the buffer when ros::Time::now() at a tf message is earlier than
 * at the previous one (a looping bag with use_sim_time); static transforms survive the clear (tf2's
 * StaticCache ignores it). A frame of the old time line (the last of a loop, still on its way at the
 * jump) is looked up in the old time line's transforms the listener kept (TfListener::
 * lookupOldTimeLine), so it is not lost with the clear. The gate counts the jumps it sees (on every
 * frame), warns once per jump and runs the callbacks given to onReset() (e.g. to clear accumulated
 * views). Frames waiting at a jump are answered as any other: transformed if their transform comes
 * within the wait, else dropped and counted.
 *
 * Hooking it into a nodelet (see doc/frames.md): a member `TransformGate gate_;`,
 * `gate_.init(getNodeHandle(), getPrivateNodeHandle(), getName());` (+ `updater.add("tf", &gate_,
 * &TransformGate::report);`) in onInit, and in the input callback
 * `gate_.apply(msg, layout, [this](const CloudMessageConstPtr& m) { if (m) process(m); });`.
 */
#pragma once

#include <diagnostic_updater/DiagnosticStatusWrapper.h>
#include <ros/ros.h>
#include <tabletop_segmentation/cloud_message.h>

#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "nodelets/pointcloud2_decoder.h"
#include "nodelets/tf_listener.h"
#include "nodelets/time_jumps.h"

namespace tabletop
{

/// \brief Transforms a typed cloud rigidly (points, and normals for the normal types). Organized
/// structure, NaN points and every other field are kept. Returns monostate for monostate.
AnyCloud transformAnyCloud(const AnyCloud& cloud, const Eigen::Isometry3d& transform);

/// \brief What a wait for a transform gave: the transform taking points from the source frame to the
/// target frame, or why there is none.
struct TfLookup
{
  bool ok = false;
  Eigen::Isometry3d transform = Eigen::Isometry3d::Identity();
  std::string why;
};

class TransformWaits;  // the frames waiting for their transforms, in order (transform_gate.cpp)

/// \brief tf2-backed frame handling for a nodelet (see the file comment).
class TransformGate
{
public:
  /// \brief Called once per frame, in order: the cloud in the target frame, or null (dropped).
  using Deliver = std::function<void(const CloudMessageConstPtr&)>;
  /// \brief Called once per wait(), in order.
  using Done = std::function<void(const TfLookup&)>;

  TransformGate() = default;
  ~TransformGate();
  TransformGate(const TransformGate&) = delete;
  TransformGate& operator=(const TransformGate&) = delete;

  /// \brief Reads ~target_frame, ~tf_timeout, ~tf_cache_time from `pnh` and listens to tf through
  /// `nh` (with `tf`, when given, instead of a listener of its own). `name` prefixes the warnings.
  /// \throws std::invalid_argument for an out-of-range ~tf_timeout or ~tf_cache_time
  void init(const ros::NodeHandle& nh, const ros::NodeHandle& pnh, const std::string& name,
            const std::string& default_target_frame = "", std::shared_ptr<TfListener> tf = nullptr);

  /// \brief Same with explicit values (no parameter lookup). \throws std::invalid_argument
  void init(const ros::NodeHandle& nh, const std::string& name, const std::string& target_frame, double timeout_s,
            double cache_time_s = 30.0, std::shared_ptr<TfListener> tf = nullptr);

  /// \brief The target frame ("" = none: apply() passes clouds through).
  const std::string& targetFrame() const { return target_frame_; }

  /// \brief The gate's tf listener and buffer (null before init()), to share with another gate.
  const std::shared_ptr<TfListener>& listener() const { return tf_; }

  /// \brief Gives `deliver` the cloud in the target frame (the same message, no copy, when it is
  /// already there or no target is set), or null when there is no transform within the timeout
  /// (dropped: warned and counted). A cloud that cannot be read is passed on unchanged, so that the
  /// stage reports it as bad input. Frames are delivered in the order they were given.
  void apply(const CloudMessageConstPtr& msg, const LayoutRequest& layout, Deliver deliver);

  /// \brief Gives `done` the transform taking points from `source` to `target` at `stamp` as soon as
  /// tf has it, or the reason there is none once the timeout is over; in the order of the calls.
  void wait(const std::string& target, const std::string& source, const ros::Time& stamp, Done done);

  /// \brief Forgets the frames still waiting (no answer for them): for a nodelet that goes away
  /// while a thread of its own waits on an answer (ViewpointSource::applyAndWait then returns null).
  void stop();

  /// \brief Counts a dropped frame and warns (throttled) with `why`; for callers that drop frames
  /// for frame reasons of their own.
  void drop(const std::string& why);

  /// \brief Checks the clock for a backwards jump (apply() does it for every frame); on a jump
  /// counts it, warns and runs the reset callbacks. Returns true on a jump.
  bool checkClock();

  /// \brief Registers a callback run after every clock jump back (from the thread that saw it).
  void onReset(std::function<void()> callback);

  /// \brief Diagnostics task: target frame, frames transformed / passed / dropped, clock jumps.
  void report(diagnostic_updater::DiagnosticStatusWrapper& stat);

  /// \brief Counters (for tests and diagnostics).
  uint64_t transformedCount() const;
  uint64_t droppedCount() const;
  uint64_t resetCount() const;

private:
  std::string name_, target_frame_;
  double timeout_s_ = 0.3;
  std::shared_ptr<TfListener> tf_;
  std::shared_ptr<TransformWaits> waits_;

  mutable std::mutex mutex_;  // guards everything below
  std::vector<std::function<void()>> reset_callbacks_;
  BackwardsClock clock_;
  uint64_t transformed_ = 0, passed_ = 0, dropped_ = 0, resets_ = 0;
  uint64_t dropped_at_last_report_ = 0, dropped_since_warning_ = 0;
  ros::WallTime last_warning_;
  std::string last_drop_;
};

}  // namespace tabletop
