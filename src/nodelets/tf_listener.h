/**
 * \file tf_listener.h
 * \brief TfListener: one tf2_ros::Buffer per nodelet, filled from /tf and /tf_static on a thread of
 * its own, that keeps the old time line's transforms for a while after the clock jumps back.
 *
 * What tf2_ros::TransformListener does, plus one thing it does not: at a jump back (ros::Time::now()
 * at a tf message earlier than at the previous one; a looping bag with use_sim_time) tf2_ros clears
 * the buffer, and the frame still on its way at the jump (the last one of a loop, in the manager's
 * queue or between two nodelets) finds its transform gone. The message that shows the jump is often
 * the next loop's /tf_static, which comes with the jump, so under load that frame was lost at every
 * loop. This listener clears the buffer as well (the new time line's transforms are stamped earlier
 * than the old ones, and tf2 would refuse them as old data), but first copies the dynamic transforms
 * of the old time line's last 2 s (wall; kept with a simulated clock only), with the static ones,
 * into a buffer of their own that it keeps for 2 s (wall). lookupOldTimeLine() answers from it for
 * a stamp of the old time line (later than the clock by more than half the jump:
 * tabletop::OldTimeLine, the rule the chain's synchronisers share); a /tf message of the old time
 * line that comes after the jump goes there too.
 */
#pragma once

#include <geometry_msgs/TransformStamped.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <tf2/buffer_core.h>
#include <tf2_msgs/TFMessage.h>
#include <tf2_ros/buffer.h>

#include <atomic>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>

#include "nodelets/time_jumps.h"

namespace tabletop
{

/// \brief A nodelet's tf: the buffer its gates look transforms up in, filled from /tf and
/// /tf_static (see the file comment).
class TfListener
{
public:
  /// \brief Subscribes to /tf and /tf_static through `nh` (its callback queue is not used: the
  /// listener has a queue and a thread of its own, as tf2_ros's does). `cache_time_s`: the history
  /// the buffer keeps.
  TfListener(const ros::NodeHandle& nh, double cache_time_s);
  ~TfListener();
  TfListener(const TfListener&) = delete;
  TfListener& operator=(const TfListener&) = delete;

  /// \brief The transforms of the current time line (static ones included).
  tf2_ros::Buffer buffer;

  /// \brief After a jump back, for 2 s (wall): the transform from `source` to `target` at a
  /// `stamp` of the old time line, when the old time line's transforms have it. False otherwise.
  bool lookupOldTimeLine(const std::string& target, const std::string& source, const ros::Time& stamp,
                         geometry_msgs::TransformStamped& out);

  /// \brief Times the buffer was cleared because the clock jumped back.
  uint64_t clears() const { return clears_.load(); }
  /// \brief Lookups lookupOldTimeLine() answered.
  uint64_t oldTimeLineLookups() const { return old_lookups_.load(); }

private:
  void onMessage(const ros::MessageEvent<const tf2_msgs::TFMessage>& event, bool is_static);
  void spin();

  ros::NodeHandle nh_;
  ros::CallbackQueue queue_;
  ros::Subscriber tf_sub_, static_sub_;
  std::atomic<bool> running_{true};
  std::thread thread_;
  double cache_time_s_;

  std::mutex mutex_;  // guards what follows (never held while the buffer runs tf2's callbacks)
  BackwardsClock clock_;
  OldTimeLine old_line_;
  /// The dynamic transforms of the last 2 s (wall), oldest first, with their publishers.
  struct Recent
  {
    ros::WallTime received;
    geometry_msgs::TransformStamped transform;
    std::string authority;
  };
  std::deque<Recent> recent_;
  /// The latest static transform of every child frame, with its publisher.
  std::map<std::string, std::pair<geometry_msgs::TransformStamped, std::string>> statics_;
  /// The old time line's transforms, while old_line_ is open.
  std::shared_ptr<tf2::BufferCore> old_;

  std::atomic<uint64_t> clears_{0}, old_lookups_{0};
};

}  // namespace tabletop
