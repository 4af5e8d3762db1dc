/**
 * \file base.h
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

#include <tabletop_segmentation/nodelets/cloud.h>
#include <tabletop_segmentation/nodelets/params_ros.h>
#include <tabletop_segmentation/nodelets/results.h>

#include <geometry_msgs/PointStamped.h>
#include <geometry_msgs/PoseArray.h>
#include <sensor_msgs/PointCloud2.h>

#include <diagnostic_updater/diagnostic_updater.h>
#include <message_filters/subscriber.h>
#include <message_filters/sync_policies/approximate_time.h>
#include <message_filters/sync_policies/exact_time.h>
#include <message_filters/synchronizer.h>
#include <nodelet_topic_tools/nodelet_lazy.h>
#include <ros/ros.h>

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <mutex>
#include <string>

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
  double last_ms_ = 0, total_ms_ = 0, max_ms_ = 0;
  ros::WallTime last_report_;
};

/// \brief Base class of every tabletop nodelet (see the file comment).
class StageNodelet : public nodelet_topic_tools::NodeletLazy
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
  /// ~markers), as the clusters stage and the composite both publish them.
  FinalOutputs advertiseFinalOutputs()
  {
    FinalOutputs out;
    out.objects = advertiseOutput<tabletop_segmentation::ObjectArray>("objects");
    out.biggest = advertiseOutput<CloudMessage>("biggest");
    out.labels = advertiseOutput<sensor_msgs::PointCloud2>("labels");
    out.centroids = advertiseOutput<geometry_msgs::PoseArray>("centroids");
    out.biggest_centroid = advertiseOutput<geometry_msgs::PointStamped>("biggest_centroid");
    out.markers = advertiseOutput<visualization_msgs::MarkerArray>("markers");
    return out;
  }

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
    explicit FrameTimer(FrameStats& stats) : stats_(stats), start_(std::chrono::steady_clock::now()) { stats_.received(); }
    void done(bool bad)
    {
      const double ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_).count();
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

  boost::recursive_mutex config_mutex_;  ///< shared by every reconfigure server of the nodelet
  LayoutRequest layout_request_;         ///< ~point_type
  bool approximate_sync_ = false;        ///< ~approximate_sync
  int queue_size_ = 5;                   ///< ~queue_size (subscribers and synchronizers)
  FrameStats stats_;

private:
  void updateDiagnostics(const ros::TimerEvent&);
  [[noreturn]] void refuse(const std::string& why);

  std::vector<std::function<void()>> starters_;

  bool debug_addresses_ = false;
  ros::Publisher address_pub_;
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  ros::Timer diagnostics_timer_;
};

/// \brief Two inputs synchronised by stamp (ExactTime, or ApproximateTime with ~approximate_sync).
/// The message_filters::Subscribers are declared before the Synchronizers (destroyed after them).
template <class M1, class M2>
class SyncedInputs2
{
public:
  using Callback = std::function<void(const boost::shared_ptr<const M1>&, const boost::shared_ptr<const M2>&)>;

  void start(ros::NodeHandle& nh, const std::string& topic1, const std::string& topic2, int queue_size, bool approximate,
             Callback cb)
  {
    callback_ = std::move(cb);
    sub1_.subscribe(nh, topic1, queue_size);
    sub2_.subscribe(nh, topic2, queue_size);
    if (approximate)
    {
      approximate_ = std::make_unique<message_filters::Synchronizer<Approximate>>(Approximate(queue_size), sub1_, sub2_);
      approximate_->registerCallback(&SyncedInputs2::call, this);
    }
    else
    {
      exact_ = std::make_unique<message_filters::Synchronizer<Exact>>(Exact(queue_size), sub1_, sub2_);
      exact_->registerCallback(&SyncedInputs2::call, this);
    }
  }

  void stop()
  {
    sub1_.unsubscribe();
    sub2_.unsubscribe();
    exact_.reset();
    approximate_.reset();
  }

private:
  using Exact = message_filters::sync_policies::ExactTime<M1, M2>;
  using Approximate = message_filters::sync_policies::ApproximateTime<M1, M2>;
  void call(const boost::shared_ptr<const M1>& a, const boost::shared_ptr<const M2>& b) { callback_(a, b); }

  message_filters::Subscriber<M1> sub1_;
  message_filters::Subscriber<M2> sub2_;
  std::unique_ptr<message_filters::Synchronizer<Exact>> exact_;
  std::unique_ptr<message_filters::Synchronizer<Approximate>> approximate_;
  Callback callback_;
};

/// \brief Three inputs synchronised by stamp, as SyncedInputs2.
template <class M1, class M2, class M3>
class SyncedInputs3
{
public:
  using Callback = std::function<void(const boost::shared_ptr<const M1>&, const boost::shared_ptr<const M2>&,
                                      const boost::shared_ptr<const M3>&)>;

  void start(ros::NodeHandle& nh, const std::string& topic1, const std::string& topic2, const std::string& topic3,
             int queue_size, bool approximate, Callback cb)
  {
    callback_ = std::move(cb);
    sub1_.subscribe(nh, topic1, queue_size);
    sub2_.subscribe(nh, topic2, queue_size);
    sub3_.subscribe(nh, topic3, queue_size);
    if (approximate)
    {
      approximate_ =
          std::make_unique<message_filters::Synchronizer<Approximate>>(Approximate(queue_size), sub1_, sub2_, sub3_);
      approximate_->registerCallback(&SyncedInputs3::call, this);
    }
    else
    {
      exact_ = std::make_unique<message_filters::Synchronizer<Exact>>(Exact(queue_size), sub1_, sub2_, sub3_);
      exact_->registerCallback(&SyncedInputs3::call, this);
    }
  }

  void stop()
  {
    sub1_.unsubscribe();
    sub2_.unsubscribe();
    sub3_.unsubscribe();
    exact_.reset();
    approximate_.reset();
  }

private:
  using Exact = message_filters::sync_policies::ExactTime<M1, M2, M3>;
  using Approximate = message_filters::sync_policies::ApproximateTime<M1, M2, M3>;
  void call(const boost::shared_ptr<const M1>& a, const boost::shared_ptr<const M2>& b,
            const boost::shared_ptr<const M3>& c)
  {
    callback_(a, b, c);
  }

  message_filters::Subscriber<M1> sub1_;
  message_filters::Subscriber<M2> sub2_;
  message_filters::Subscriber<M3> sub3_;
  std::unique_ptr<message_filters::Synchronizer<Exact>> exact_;
  std::unique_ptr<message_filters::Synchronizer<Approximate>> approximate_;
  Callback callback_;
};

/// \brief Calls f(cloud) when `cloud` holds one of the input types (XYZ, XYZRGB, XYZI); false otherwise.
template <class F>
bool visitInputTypes(const AnyCloud& cloud, F&& f)
{
  return std::visit(
      [&](const auto& c) -> bool {
        using C = std::decay_t<decltype(c)>;
        if constexpr (std::is_same_v<C, CloudConstPtr<pcl::PointXYZ>> || std::is_same_v<C, CloudConstPtr<pcl::PointXYZRGB>> ||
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
      [&](const auto& c) -> bool {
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
