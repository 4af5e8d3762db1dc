/**
 * \file transform_gate.h
 * \brief TransformGate: brings incoming clouds into a target frame with tf2, for any nodelet.
 *
 * One gate = one tf2_ros::Buffer, filled by the gate's own subscriptions to /tf and /tf_static,
 * served on the gate's own callback queue and thread (so a callback that waits for a transform
 * never blocks the tf updates it waits for).
 *
 * Parameters (read by init() from the nodelet's private namespace):
 *  - `~target_frame` (string, default: the given default, usually "" = leave clouds in their own frame)
 *  - `~tf_timeout` (double, wall seconds, default 0.3, 0 .. 10): longest wait for a transform
 *  - `~tf_cache_time` (double, seconds, default 30, 1 .. 3600): history the buffer keeps
 *
 * apply() returns the cloud in the target frame (the same message, no copy, when it is already
 * there or no target is set), or null when no transform is available within tf_timeout: the frame
 * is dropped, counted, and reported by one warning at most every 5 s that names the frames, the
 * stamp and tf's reason.
 *
 * Clock jumps: when ros::Time::now() goes backwards (a looping bag with use_sim_time), the buffer
 * is cleared (static transforms are kept: they are re-inserted, and so are the dynamic ones received
 * in the last 2 s that are stamped nearer the new time than the old one: they belong to the new time
 * line but may arrive before this process sees the new clock), a warning says so, the reset is
 * counted and every callback given to onReset() runs (e.g. to clear synchronizers or accumulated
 * views). Frames after the jump are processed as soon as their transforms arrive. The transforms of
 * the old time line (stamped later than the clock by more than half the jump) go to a second buffer
 * that lives 2 s (wall): a
 * cloud of the old time line still in flight at the jump (the last frame of a bag loop) is still
 * transformed, and old transforms that arrive late never mix with the new time line's.
 *
 * Hooking it into a nodelet takes three lines (see doc/frames.md): a member `TransformGate gate_;`,
 * `gate_.init(getNodeHandle(), getPrivateNodeHandle(), getName());` (+ `updater.add("tf", &gate_,
 * &TransformGate::report);`) in onInit, and `msg = gate_.apply(msg, layout); if (!msg) return;`
 * at the top of the input callback.
 */
#pragma once

#include <diagnostic_updater/DiagnosticStatusWrapper.h>
#include <geometry_msgs/TransformStamped.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <tabletop_segmentation/cloud_message.h>
#include <tf2_msgs/TFMessage.h>
#include <tf2_ros/buffer.h>

#include <Eigen/Geometry>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "nodelets/pointcloud2_decoder.h"
#include "nodelets/time_jumps.h"

namespace tabletop
{

/// \brief Transforms a typed cloud rigidly (points, and normals for the normal types). Organized
/// structure, NaN points and every other field are kept. Returns monostate for monostate.
AnyCloud transformAnyCloud(const AnyCloud& cloud, const Eigen::Isometry3d& transform);

/// \brief tf2-backed frame handling for a nodelet (see the file comment).
class TransformGate
{
public:
  TransformGate() = default;
  ~TransformGate();
  TransformGate(const TransformGate&) = delete;
  TransformGate& operator=(const TransformGate&) = delete;

  /// \brief Reads ~target_frame, ~tf_timeout, ~tf_cache_time from `pnh` and starts listening to
  /// /tf and /tf_static through `nh`. `name` prefixes the warnings.
  /// \throws std::invalid_argument for an out-of-range ~tf_timeout or ~tf_cache_time
  void init(const ros::NodeHandle& nh, const ros::NodeHandle& pnh, const std::string& name,
            const std::string& default_target_frame = "");

  /// \brief Same with explicit values (no parameter lookup). \throws std::invalid_argument
  void init(const ros::NodeHandle& nh, const std::string& name, const std::string& target_frame, double timeout_s,
            double cache_time_s = 30.0);

  /// \brief The target frame ("" = none: apply() passes clouds through).
  const std::string& targetFrame() const { return target_frame_; }

  /// \brief The cloud in the target frame, or null (dropped: warned and counted). A cloud that
  /// cannot be read is passed through unchanged, so that the stage reports it as bad input.
  CloudMessageConstPtr apply(const CloudMessageConstPtr& msg, const LayoutRequest& layout = LayoutRequest());

  /// \brief The transform taking points from `source` to `target` at `stamp`, waiting at most the
  /// gate's timeout. On failure returns false and, when `why` is given, tf's reason. `old_time_line`,
  /// when given, says whether the old time line's transforms were used (see OldTimeLine).
  bool lookup(const std::string& target, const std::string& source, const ros::Time& stamp, Eigen::Isometry3d& out,
              std::string* why = nullptr, bool* old_time_line = nullptr);

  /// \brief Counts a dropped frame and warns (throttled) with `why`; for callers that drop frames
  /// for frame reasons of their own.
  void drop(const std::string& why);

  /// \brief Checks the clock for a backwards jump (done by apply() and on every tf message too);
  /// on a jump resets the buffer and runs the reset callbacks. Returns true when it reset.
  bool checkClock();

  /// \brief Registers a callback run after every clock-jump reset (from the thread that saw it).
  void onReset(std::function<void()> callback);

  /// \brief Diagnostics task: target frame, frames transformed / passed / dropped, resets.
  void report(diagnostic_updater::DiagnosticStatusWrapper& stat);

  /// \brief The gate's tf buffer (one per gate).
  tf2_ros::Buffer& buffer() { return *buffer_; }

  /// \brief Counters (for tests and diagnostics).
  uint64_t transformedCount() const;
  uint64_t droppedCount() const;
  uint64_t resetCount() const;

private:
  void onTf(const tf2_msgs::TFMessage::ConstPtr& msg, bool is_static);
  void resetBuffer(const ros::Time& from, const ros::Time& to);
  /// The buffer of the time line before the last jump when `stamp` belongs to it (OldTimeLine);
  /// else null.
  std::shared_ptr<tf2::BufferCore> previousFor(const ros::Time& stamp);

  std::string name_, target_frame_;
  double timeout_s_ = 0.3, cache_time_s_ = 30.0;
  std::unique_ptr<tf2_ros::Buffer> buffer_;
  ros::CallbackQueue tf_queue_;
  std::unique_ptr<ros::AsyncSpinner> tf_spinner_;
  ros::Subscriber tf_sub_, tf_static_sub_;

  mutable std::mutex mutex_;                                                      // guards everything below
  std::map<std::string, geometry_msgs::TransformStamped> statics_;                // by child frame
  std::deque<std::pair<ros::WallTime, geometry_msgs::TransformStamped>> recent_;  // dynamic, last 2 s (wall)
  std::vector<std::function<void()>> reset_callbacks_;
  BackwardsClock clock_;
  std::shared_ptr<tf2::BufferCore> previous_;  // the old time line's transforms, after a jump
  OldTimeLine old_line_;                       // which stamps are the old time line's
  uint64_t transformed_ = 0, passed_ = 0, dropped_ = 0, resets_ = 0, previous_transformed_ = 0;
  uint64_t dropped_at_last_report_ = 0, dropped_since_warning_ = 0;
  ros::WallTime last_warning_;
  std::string last_drop_;
};

}  // namespace tabletop
