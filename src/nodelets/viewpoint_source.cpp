#include "nodelets/viewpoint_source.h"

#include <ros/ros.h>

#include <future>
#include <memory>
#include <sstream>

namespace tabletop
{

void ViewpointSource::init(const ros::NodeHandle& nh, const ros::NodeHandle& pnh, const std::string& name,
                           std::shared_ptr<TfListener> tf)
{
  name_ = name;
  pnh.param<std::string>("viewpoint_frame", frame_, "");
  if (!frame_.empty() && frame_[0] == '/') frame_.erase(0, 1);
  if (frame_.empty()) return;
  double timeout = 0.3, cache = 30.0;
  pnh.param("tf_timeout", timeout, timeout);
  pnh.param("tf_cache_time", cache, cache);
  gate_.init(nh, name + " (viewpoint)", "", timeout, cache, std::move(tf));
}

CloudMessageConstPtr ViewpointSource::applyAndWait(const CloudMessageConstPtr& msg, const LayoutRequest& layout)
{
  auto answer = std::make_shared<std::promise<CloudMessageConstPtr>>();
  std::future<CloudMessageConstPtr> future = answer->get_future();
  apply(msg, layout, [answer](const CloudMessageConstPtr& m) { answer->set_value(m); });
  try
  {
    return future.get();
  }
  catch (const std::future_error&)
  {
    return nullptr;  // the gate was stopped (the nodelet goes away)
  }
}

void ViewpointSource::apply(const CloudMessageConstPtr& msg, const LayoutRequest& layout,
                            TransformGate::Deliver deliver)
{
  if (!msg || frame_.empty())
  {
    deliver(msg);
    return;
  }
  gate_.checkClock();
  AnyCloud in;
  if (!resolveCloud(*msg, layout, in).empty())
  {
    deliver(msg);  // unreadable: the stage reports it
    return;
  }
  std::string source = msg->header.frame_id;
  if (!source.empty() && source[0] == '/') source.erase(0, 1);
  std::ostringstream stamp;
  stamp << msg->header.stamp;
  const std::string prefix =
      "dropping the cloud stamped " + stamp.str() + ": cannot place the viewpoint frame '" + frame_ + "' in it: ";
  // The viewpoint frame in the cloud's frame: the transform from the viewpoint frame to the cloud's.
  // A cloud without a frame_id waits for nothing, but takes its turn.
  const std::string target = source.empty() ? frame_ : source;
  gate_.wait(target, frame_, msg->header.stamp,
             [this, msg, in, deliver, prefix, no_frame = source.empty()](const TfLookup& r)
             {
               std::string why;
               if (no_frame)
                 why = "it has no frame_id";
               else if (!r.ok)
                 why = "no transform from '" + frame_ + "' to '" + msg->header.frame_id +
                       "' within the tf timeout: " + r.why;
               if (!why.empty())
               {
                 {
                   std::lock_guard<std::mutex> lock(mutex_);
                   ++dropped_;
                   last_drop_ = prefix + why;
                 }
                 gate_.drop(prefix + why);  // one warning at most every 5 s
                 deliver(nullptr);
                 return;
               }
               const Eigen::Vector4f origin(float(r.transform.translation().x()), float(r.transform.translation().y()),
                                            float(r.transform.translation().z()), 0.0f);
               const Eigen::Quaternionf orientation(r.transform.linear().cast<float>());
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
                       auto copy = c ? boost::make_shared<pcl::PointCloud<PointT>>(*c)
                                     : boost::make_shared<pcl::PointCloud<PointT>>();
                       copy->sensor_origin_ = origin;
                       copy->sensor_orientation_ = orientation;
                       return CloudConstPtr<PointT>(copy);
                     }
                   },
                   in);
               {
                 std::lock_guard<std::mutex> lock(mutex_);
                 ++set_;
               }
               deliver(out);
             });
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
