#include "nodelets/viewpoint_source.h"

#include <ros/ros.h>

namespace tabletop
{

void ViewpointSource::init(const ros::NodeHandle& nh, const ros::NodeHandle& pnh, const std::string& name)
{
  name_ = name;
  pnh.param<std::string>("viewpoint_frame", frame_, "");
  if (!frame_.empty() && frame_[0] == '/') frame_.erase(0, 1);
  if (frame_.empty()) return;
  double timeout = 0.3, cache = 30.0;
  pnh.param("tf_timeout", timeout, timeout);
  pnh.param("tf_cache_time", cache, cache);
  gate_.init(nh, name + " (viewpoint)", "", timeout, cache);
}

CloudMessageConstPtr ViewpointSource::apply(const CloudMessageConstPtr& msg, const LayoutRequest& layout)
{
  if (!msg || frame_.empty()) return msg;
  gate_.checkClock();
  AnyCloud in;
  if (!resolveCloud(*msg, layout, in).empty()) return msg;  // unreadable: the stage reports it
  std::string source = msg->header.frame_id;
  if (!source.empty() && source[0] == '/') source.erase(0, 1);
  std::ostringstream stamp;
  stamp << msg->header.stamp;
  Eigen::Isometry3d viewpoint = Eigen::Isometry3d::Identity();  // the viewpoint frame in the cloud's frame
  std::string why;
  if (source.empty())
    why = "it has no frame_id";
  else if (source != frame_ && !gate_.lookup(source, frame_, msg->header.stamp, viewpoint, &why))
    why = "no transform from '" + frame_ + "' to '" + source + "' within the tf timeout: " + why;
  if (!why.empty())
  {
    const std::string text = "dropping the cloud stamped " + stamp.str() + ": cannot place the viewpoint frame '" +
                             frame_ + "' in it: " + why;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++dropped_;
      last_drop_ = text;
    }
    gate_.drop(text);  // one warning at most every 5 s
    return nullptr;
  }
  const Eigen::Vector4f origin(float(viewpoint.translation().x()), float(viewpoint.translation().y()),
                               float(viewpoint.translation().z()), 0.0f);
  const Eigen::Quaternionf orientation(viewpoint.linear().cast<float>());
  auto out = boost::make_shared<CloudMessage>();
  out->header = msg->header;
  out->cloud = std::visit(
      [&](const auto& c) -> AnyCloud
      {
        using C = std::decay_t<decltype(c)>;
        if constexpr (std::is_same_v<C, std::monostate>)
          return std::monostate{};
        else
        {
          using PointT = typename std::remove_const_t<typename C::element_type>::PointType;
          auto copy =
              c ? boost::make_shared<pcl::PointCloud<PointT>>(*c) : boost::make_shared<pcl::PointCloud<PointT>>();
          copy->sensor_origin_ = origin;
          copy->sensor_orientation_ = orientation;
          return CloudConstPtr<PointT>(copy);
        }
      },
      in);
  std::lock_guard<std::mutex> lock(mutex_);
  ++set_;
  return out;
}

void ViewpointSource::report(diagnostic_updater::DiagnosticStatusWrapper& stat)
{
  std::lock_guard<std::mutex> lock(mutex_);
  if (dropped_ > dropped_at_last_report_)
    stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "frames dropped: no transform for the viewpoint frame");
  else
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK,
                 frame_.empty() ? "no viewpoint frame (the cloud's own sensor origin)" : "ok");
  dropped_at_last_report_ = dropped_;
  stat.add("viewpoint frame", frame_.empty() ? std::string("(the cloud's sensor origin)") : frame_);
  stat.add("frames given the viewpoint", set_);
  stat.add("frames dropped (no viewpoint transform)", dropped_);
  stat.add("last drop", last_drop_);
}

uint64_t ViewpointSource::setCount() const
{
  std::lock_guard<std::mutex> lock(mutex_);
  return set_;
}

uint64_t ViewpointSource::droppedCount() const
{
  std::lock_guard<std::mutex> lock(mutex_);
  return dropped_;
}

}  // namespace tabletop
