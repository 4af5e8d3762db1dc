/**
 * \file stage_nodelet.h
 * \brief StageNodelet: the glue every tabletop nodelet shares (template method).
 *
 * onInit() (final) does, in this order: NodeletLazy::onInit(); the common parameters
 * (~point_type, ~approximate_sync, ~queue_size, ~debug_addresses); the stage's parameters and
 * dynamic_reconfigure servers (initParams(), may throw: an invalid parameter stops the nodelet with
 * a ROS_FATAL naming it, before anything is advertised); the stage's publishers (advertiseOutputs(),
 * through NodeletLazy::advertise so that the stage subscribes only while someone listens);
 * diagnostics; NodeletLazy::onInitPostProcess() (subscribes at once when ~lazy is false).
 */
#pragma once

#include <diagnostic_updater/diagnostic_updater.h>
#include <geometry_msgs/PointStamped.h>
#include <geometry_msgs/PoseArray.h>
#include <message_filters/sync_policies/approximate_time.h>
#include <message_filters/sync_policies/exact_time.h>
#include <message_filters/synchronizer.h>
#include <nodelet_topic_tools/nodelet_lazy.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "nodelets/cloud_subscriber.h"
#include "nodelets/final_outputs.h"
#include "nodelets/lazy_input.h"
#include "nodelets/params_ros.h"
#include "nodelets/pointcloud2_decoder.h"
#include "nodelets/synced_inputs.h"
#include "nodelets/transform_gate.h"
#include "nodelets/viewpoint_source.h"

namespace tabletop
{

/// \brief Frame counters and timings behind a nodelet's diagnostics.
class FrameStats
{
public:
  /// \brief One input frame arrived.
  void received();
  /// \brief One frame was processed in `ms` milliseconds (bad: it was answered with an empty result).
  void processed(double ms, bool bad);
  /// \brief Diagnostics task: input rate, processing time, frames dropped / bad.
  void report(diagnostic_updater::DiagnosticStatusWrapper& stat);

private:
  std::mutex mutex_;
  uint64_t received_ = 0, processed_ = 0, bad_ = 0, received_at_last_report_ = 0;
  uint64_t given_back_ = 0;  ///< frames before which retained memory was given back (malloc_tuning.h)
  double last_ms_ = 0, total_ms_ = 0, max_ms_ = 0;
  ros::WallTime last_report_;
};

/// \brief Base class of every tabletop nodelet (see the file comment).
class StageNodelet : public LazyInputNodelet
{
public:
  ~StageNodelet() override;

protected:
  void onInit() final;

  /// \brief Reads the stage's own parameters and starts its reconfigure servers. Throw
  /// InvalidParameter (or std::runtime_error) for an impossible configuration.
  virtual void initParams() = 0;
  /// \brief Advertises the stage's outputs with advertiseOutput<T>().
  virtual void advertiseOutputs() = 0;
  /// \brief Lets a stage add its own diagnostics tasks (called once, after the base's).
  virtual void addDiagnostics(diagnostic_updater::Updater& /*updater*/) {}

  /// \brief A lazy publisher in the private namespace.
  template <class M>
  ros::Publisher advertiseOutput(const std::string& topic, bool latch = false)
  {
    return advertise<M>(*pnh_, topic, 1, latch);
  }

  /// \brief The six final outputs (~objects, ~biggest, ~labels, ~centroids, ~biggest_centroid,
  /// ~markers), as the last step of the chain, the clusters stage and the composite all publish
  /// them, with a publisher queue of kFinalOutputQueue: roscpp's queue of 1 dropped results
  /// (without a count) for a listener over TCP that fell behind for a moment, as when the frames
  /// queued behind a slow one come out together. (roscpp keeps the queue size of a topic's first
  /// advertise, so a stage advertises these once, here.)
  FinalOutputs advertiseFinalOutputs()
  {
    FinalOutputs out;
    out.objects = advertise<tabletop_segmentation::ObjectArray>(*pnh_, "objects", kFinalOutputQueue);
    out.biggest = advertise<CloudMessage>(*pnh_, "biggest", kFinalOutputQueue);
    out.labels = advertise<sensor_msgs::PointCloud2>(*pnh_, "labels", kFinalOutputQueue);
    out.centroids = advertise<geometry_msgs::PoseArray>(*pnh_, "centroids", kFinalOutputQueue);
    out.biggest_centroid = advertise<geometry_msgs::PointStamped>(*pnh_, "biggest_centroid", kFinalOutputQueue);
    out.markers = advertise<visualization_msgs::MarkerArray>(*pnh_, "markers", kFinalOutputQueue);
    return out;
  }
  static constexpr int kFinalOutputQueue = 50;

  /// \brief Typed cloud of an incoming message (see resolveCloud). On failure: warns (throttled)
  /// and returns false; the caller then publishes its empty result.
  bool resolveInput(const CloudMessage& msg, AnyCloud& out, const char* input_name = "input");

  /// \brief Warns about a frame answered with an empty result, at most once per 5 s per reason kind.
  void warnFrame(const std::string& why);

  /// \brief Debug (~debug_addresses): publishes the address of a received / published cloud.
  void publishAddress(const CloudMessage& msg, bool input);

  /// \brief Measures one frame: construct when it arrives, call done() when its outputs are out.
  class FrameTimer
  {
  public:
    explicit FrameTimer(FrameStats& stats) : stats_(stats), start_(std::chrono::steady_clock::now())
    {
      stats_.received();
    }
    void done(bool bad)
    {
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_).count();
      stats_.processed(ms, bad);
    }

  private:
    FrameStats& stats_;
    std::chrono::steady_clock::time_point start_;
  };

  /// \brief A reconfigurable parameter set in the namespace `ns` (relative to the private one,
  /// "" = the private namespace itself): read and validated now (throws), its dynamic_reconfigure
  /// server started by onInit() once every parameter of the nodelet proved valid.
  template <class P, class ConfigT>
  std::unique_ptr<ReconfigurableParams<P, ConfigT>> makeParams(const std::string& stage, const std::string& ns = "")
  {
    auto params = std::make_unique<ReconfigurableParams<P, ConfigT>>(stage, config_mutex_);
    params->load(ns.empty() ? *pnh_ : ros::NodeHandle(*pnh_, ns));
    auto* raw = params.get();
    starters_.push_back([raw] { raw->start(); });
    return params;
  }

  /// \brief Runs `start` once every parameter of the nodelet proved valid (a reconfigure server).
  void startLater(std::function<void()> start) { starters_.push_back(std::move(start)); }

  /// \brief Keeps the input subscribed while `on` (a ~segment request waits for the next cloud),
  /// whoever listens; when it ends, lazy subscription decides again (unsubscribes when nobody listens).
  void holdInput(bool on);
  void connectionCallback(const ros::SingleSubscriberPublisher& pub) override;

  boost::recursive_mutex config_mutex_;  ///< shared by every reconfigure server of the nodelet
  LayoutRequest layout_request_;         ///< ~point_type
  bool approximate_sync_ = false;        ///< ~approximate_sync
  int queue_size_ = 5;                   ///< ~queue_size (subscribers and synchronizers)
  FrameStats stats_;

private:
  void updateDiagnostics(const ros::WallTimerEvent&);
  [[noreturn]] void refuse(const std::string& why);

  std::vector<std::function<void()>> starters_;
  bool input_held_ = false;  ///< holdInput(true): guarded by connection_mutex_

  bool debug_addresses_ = false;
  ros::Publisher address_pub_;
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  ros::WallTimer diagnostics_timer_;
};

/// \brief Calls f(cloud) when `cloud` holds one of the input types (XYZ, XYZRGB, XYZI); false otherwise.
template <class F>
bool visitInputTypes(const AnyCloud& cloud, F&& f)
{
  return std::visit(
      [&](const auto& c) -> bool
      {
        using C = std::decay_t<decltype(c)>;
        if constexpr (std::is_same_v<C, CloudConstPtr<pcl::PointXYZ>> ||
                      std::is_same_v<C, CloudConstPtr<pcl::PointXYZRGB>> ||
                      std::is_same_v<C, CloudConstPtr<pcl::PointXYZI>>)
        {
          f(c);
          return true;
        }
        else
          return false;
      },
      cloud);
}

/// \brief Calls f(cloud) when `cloud` holds one of the normal types; false otherwise.
template <class F>
bool visitNormalTypes(const AnyCloud& cloud, F&& f)
{
  return std::visit(
      [&](const auto& c) -> bool
      {
        using C = std::decay_t<decltype(c)>;
        if constexpr (std::is_same_v<C, CloudConstPtr<pcl::PointNormal>> ||
                      std::is_same_v<C, CloudConstPtr<pcl::PointXYZRGBNormal>> ||
                      std::is_same_v<C, CloudConstPtr<pcl::PointXYZINormal>>)
        {
          f(c);
          return true;
        }
        else
          return false;
      },
      cloud);
}

}  // namespace tabletop
