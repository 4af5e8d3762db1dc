/**
 * \file segment_service.h
 * \brief Results on request for the composite nodelet and the chain's last step: the `~segment` service
 * (tabletop_segmentation/Segment) and the `~find_objects` action (tabletop_segmentation/FindObjects):
 * the result of a cloud given in the request, or of the next cloud(s) that arrive on ~input.
 *
 * Both are served on their own callback queue and threads, so that a request waiting for the next
 * cloud blocks none of the manager's workers. While a request waits, the nodelet keeps its input
 * subscribed (lazy subscription otherwise subscribes only while someone listens to an output).
 */
#pragma once

#include <actionlib/server/simple_action_server.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <tabletop_segmentation/FindObjectsAction.h>
#include <tabletop_segmentation/ObjectArray.h>
#include <tabletop_segmentation/Segment.h>

#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>

#include "nodelets/pointcloud2_decoder.h"

namespace tabletop
{

/// \brief See the file's description.
class SegmentService
{
public:
  /// Runs the nodelet's whole frame path on a cloud (it publishes, and its result reaches onResult()).
  using Process = std::function<void(const CloudMessageConstPtr&)>;
  /// Keeps the input subscribed while true (a request waits for the next cloud).
  using HoldInput = std::function<void(bool)>;

  ~SegmentService() { stop(); }

  /// \brief Advertises `~segment` and `~find_objects` in pnh's namespace. `~segment_timeout`
  /// (double, 5 s, > 0) is the wait of a request with timeout 0.
  /// \throws InvalidParameter for a bad ~segment_timeout
  void start(const ros::NodeHandle& pnh, const std::string& input_topic, Process process, HoldInput hold);

  /// \brief Stops serving (waiting requests end with a timeout status).
  void stop();

  /// \brief Refuses requests that hold a cloud, with the status "invalid request: <why>" (the
  /// chain's last step without the list it ends cannot run a cloud through it). "" serves them.
  void refuseGivenClouds(const std::string& why) { refuse_given_ = why; }

  /// \brief Every result the nodelet publishes (FinalOutputs::on_result).
  void onResult(const tabletop_segmentation::ObjectArrayConstPtr& result);

private:
  /// One request's answer.
  struct Outcome
  {
    bool success = false;
    std::string status;
    tabletop_segmentation::ObjectArrayConstPtr result;  ///< null when !success
  };

  bool serve(tabletop_segmentation::Segment::Request& req, tabletop_segmentation::Segment::Response& res);
  void execute(const tabletop_segmentation::FindObjectsGoalConstPtr& goal);
  /// "" or why the timeout is refused.
  std::string checkTimeout(double timeout) const;
  /// Processes a given cloud (validated here).
  Outcome segmentGiven(const sensor_msgs::PointCloud2& cloud);
  /// Waits for the result of the next cloud on ~input; ends early when `cancelled` is set.
  Outcome waitNext(double timeout, const bool* cancelled = nullptr);
  /// Wakes the waits (to look at their cancel flag).
  void wake();

  Process process_;
  HoldInput hold_;
  std::string input_topic_;
  std::string refuse_given_;
  double default_timeout_ = 5.0;
  ros::CallbackQueue queue_;
  std::unique_ptr<ros::NodeHandle> nh_;
  std::unique_ptr<ros::AsyncSpinner> spinner_;
  ros::ServiceServer server_;
  std::unique_ptr<actionlib::SimpleActionServer<tabletop_segmentation::FindObjectsAction>> action_;
  bool action_cancelled_ = false;  ///< guarded by mutex_

  std::mutex process_mutex_;  ///< one given cloud at a time
  std::mutex hold_mutex_;     ///< waiting_ and the hold_ calls
  int waiting_ = 0;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::thread::id capture_thread_;  ///< the thread running a given cloud: its result is that request's
  tabletop_segmentation::ObjectArrayConstPtr captured_;
  uint64_t results_ = 0;  ///< results of clouds from ~input so far
  tabletop_segmentation::ObjectArrayConstPtr last_;
  bool stopping_ = false;
};

}  // namespace tabletop
