// tabletop_segmentation/CloudAccumulator (library tabletop_frames_nodelets, frames_plugins.xml):
//
// tabletop_segmentation/CloudAccumulator: ~input views -> ~output, the voxel-merged fusion
//   (tabletop::ViewFusion) of the last ~max_views views (0 = all since the last reset), each
//   transformed into ~fixed_frame first. Services ~reset (std_srvs/Empty) and ~publish
//   (std_srvs/Trigger: publish the fused cloud now). Not lazy: it accumulates without listeners.
#include <diagnostic_updater/diagnostic_updater.h>
#include <nodelet/nodelet.h>
#include <nodelet_topic_tools/nodelet_lazy.h>
#include <ros/ros.h>
#include <std_srvs/Empty.h>
#include <std_srvs/Trigger.h>
#include <tabletop_segmentation/cloud_message.h>
#include <tabletop_segmentation/fusion.h>

#include <boost/make_shared.hpp>
#include <memory>
#include <mutex>
#include <pluginlib/class_list_macros.hpp>
#include <stdexcept>
#include <string>

#include "nodelets/cloud_subscriber.h"
#include "nodelets/pointcloud2_decoder.h"
#include "nodelets/transform_gate.h"

namespace tabletop
{

/// \brief Fuses views in a fixed frame (see the file comment).
class CloudAccumulatorNodelet : public nodelet::Nodelet
{
public:
  ~CloudAccumulatorNodelet() override
  {
    diagnostics_timer_.stop();
    sub_.shutdown();
  }

private:
  void onInit() override
  {
    ros::NodeHandle& nh = getNodeHandle();
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    std::string fixed_frame;
    double timeout = 0.3, cache = 30.0;
    FusionParams params;
    try
    {
      layout_ = readLayoutParam(pnh, getName());
      pnh.param<std::string>("fixed_frame", fixed_frame, "base_link");
      pnh.param("tf_timeout", timeout, timeout);
      pnh.param("tf_cache_time", cache, cache);
      pnh.param("leaf_size", params.leaf_size, params.leaf_size);
      pnh.param("max_views", params.max_views, 5);
      pnh.param("min_views", min_views_, 1);
      pnh.param("publish_every_view", publish_every_view_, true);
      pnh.param("queue_size", queue_size_, queue_size_);
      if (fixed_frame.empty()) throw std::invalid_argument("~fixed_frame must not be empty");
      if (min_views_ < 1) throw std::invalid_argument("~min_views must be >= 1");
      if (queue_size_ < 1) throw std::invalid_argument("~queue_size must be >= 1");
      xyz_.setParams(params);
      xyzrgb_.setParams(params);
      xyzi_.setParams(params);
      gate_.init(nh, getName(), fixed_frame, timeout, cache);
    }
    catch (const std::exception& e)
    {
      NODELET_FATAL_STREAM(getName() << ": " << e.what() << "; the nodelet does nothing");
      return;
    }
    gate_.onReset(
        [this]()
        {
          std::lock_guard<std::mutex> lock(mutex_);
          clearLocked();
          NODELET_WARN_STREAM(getName() << ": clock jumped back: accumulated views cleared");
        });
    pub_ = pnh.advertise<CloudMessage>("output", 1);
    reset_srv_ = pnh.advertiseService("reset", &CloudAccumulatorNodelet::onReset, this);
    publish_srv_ = pnh.advertiseService("publish", &CloudAccumulatorNodelet::onPublish, this);
    updater_ = std::make_unique<diagnostic_updater::Updater>(nh, pnh, getName());
    updater_->setHardwareID("none");
    updater_->add("tf", &gate_, &TransformGate::report);
    updater_->add("fusion", this, &CloudAccumulatorNodelet::report);
    diagnostics_timer_ =
        pnh.createWallTimer(ros::WallDuration(1.0), [this](const ros::WallTimerEvent&) { updater_->force_update(); });
    sub_ = subscribeCloud(pnh, "input", queue_size_, [this](const CloudMessageConstPtr& m) { onCloud(m); });
  }

  void onCloud(const CloudMessageConstPtr& msg)
  {
    gate_.apply(msg, layout_,
                [this](const CloudMessageConstPtr& view)
                {
                  if (view) addView(view);  // else dropped by the gate (warned, counted)
                });
  }

  void addView(const CloudMessageConstPtr& view)
  {
    AnyCloud cloud;
    const std::string why = resolveCloud(*view, layout_, cloud);
    if (!why.empty())
    {
      warn("ignoring a bad view: " + why);
      return;
    }
    std::lock_guard<std::mutex> lock(mutex_);
    const int type = typeIndex(cloud);
    if (type < 0)
    {
      warn("ignoring a view of type " + describe(cloud) + ": expected xyz, xyzrgb or xyzi");
      return;
    }
    if (active_type_ >= 0 && type != active_type_)
    {
      warn("the views changed point type (now " + describe(cloud) + "): accumulated views cleared");
      clearLocked();
    }
    active_type_ = type;
    last_header_ = view->header;
    if (type == 0)
      xyz_.addView(*std::get<CloudConstPtr<pcl::PointXYZ>>(cloud));
    else if (type == 1)
      xyzrgb_.addView(*std::get<CloudConstPtr<pcl::PointXYZRGB>>(cloud));
    else
      xyzi_.addView(*std::get<CloudConstPtr<pcl::PointXYZI>>(cloud));
    ++views_received_;
    if (publish_every_view_ && viewCountLocked() >= static_cast<std::size_t>(min_views_)) publishLocked();
  }

  static int typeIndex(const AnyCloud& cloud)
  {
    if (std::holds_alternative<CloudConstPtr<pcl::PointXYZ>>(cloud)) return 0;
    if (std::holds_alternative<CloudConstPtr<pcl::PointXYZRGB>>(cloud)) return 1;
    if (std::holds_alternative<CloudConstPtr<pcl::PointXYZI>>(cloud)) return 2;
    return -1;
  }

  std::size_t viewCountLocked() const
  {
    return active_type_ == 0   ? xyz_.viewCount()
           : active_type_ == 1 ? xyzrgb_.viewCount()
           : active_type_ == 2 ? xyzi_.viewCount()
                               : 0;
  }

  template <typename PointT>
  std::size_t publishFused(const ViewFusion<PointT>& fusion)
  {
    auto fused = boost::make_shared<pcl::PointCloud<PointT>>();
    fusion.fused(*fused);
    pub_.publish(CloudMessageConstPtr(makeCloudMessage<PointT>(last_header_, CloudConstPtr<PointT>(fused))));
    return fused->size();
  }

  /// Publishes the fused cloud (empty, in the fixed frame, when there is no view). Returns its size.
  std::size_t publishLocked()
  {
    std_msgs::Header header = last_header_;
    header.frame_id = gate_.targetFrame();
    last_header_ = header;
    std::size_t n = 0;
    if (active_type_ == 0)
      n = publishFused(xyz_);
    else if (active_type_ == 1)
      n = publishFused(xyzrgb_);
    else if (active_type_ == 2)
      n = publishFused(xyzi_);
    else
      pub_.publish(CloudMessageConstPtr(
          makeCloudMessage<pcl::PointXYZ>(header, boost::make_shared<pcl::PointCloud<pcl::PointXYZ>>())));
    last_fused_points_ = n;
    ++published_;
    return n;
  }

  void clearLocked()
  {
    xyz_.reset();
    xyzrgb_.reset();
    xyzi_.reset();
    active_type_ = -1;
    ++resets_;
  }

  bool onReset(std_srvs::Empty::Request&, std_srvs::Empty::Response&)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    clearLocked();
    NODELET_INFO_STREAM(getName() << ": accumulated views cleared (~reset)");
    return true;
  }

  bool onPublish(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const std::size_t views = viewCountLocked();
    const std::size_t n = publishLocked();
    res.success = views > 0;
    res.message = "published " + std::to_string(n) + " fused points from " + std::to_string(views) + " view(s)";
    return true;
  }

  void report(diagnostic_updater::DiagnosticStatusWrapper& stat)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "ok");
    stat.add("fixed frame", gate_.targetFrame());
    stat.add("views received", views_received_);
    stat.add("views kept", viewCountLocked());
    stat.add("fused points (last published)", last_fused_points_);
    stat.add("fused clouds published", published_);
    stat.add("resets", resets_);
  }

  void warn(const std::string& why)
  {
    const ros::WallTime now = ros::WallTime::now();
    if (last_warning_.isZero() || (now - last_warning_).toSec() >= 5.0)
    {
      last_warning_ = now;
      NODELET_WARN_STREAM(getName() << ": " << why);
    }
  }

  TransformGate gate_;
  LayoutRequest layout_;
  int queue_size_ = 10, min_views_ = 1;
  bool publish_every_view_ = true;
  std::mutex mutex_;  // guards the fusions and everything below
  ViewFusion<pcl::PointXYZ> xyz_;
  ViewFusion<pcl::PointXYZRGB> xyzrgb_;
  ViewFusion<pcl::PointXYZI> xyzi_;
  int active_type_ = -1;
  std_msgs::Header last_header_;
  uint64_t views_received_ = 0, published_ = 0, resets_ = 0;
  std::size_t last_fused_points_ = 0;
  ros::WallTime last_warning_;
  ros::Subscriber sub_;
  ros::Publisher pub_;
  ros::ServiceServer reset_srv_, publish_srv_;
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  ros::WallTimer diagnostics_timer_;
};

}  // namespace tabletop

PLUGINLIB_EXPORT_CLASS(tabletop::CloudAccumulatorNodelet, nodelet::Nodelet)
