// TransformGate: tf2 frame handling shared by the nodelets that need frames (see transform_gate.h).
#include "nodelets/transform_gate.h"

#include <pcl/common/transforms.h>
#include <pcl/type_traits.h>
#include <ros/callback_queue.h>
#include <tf2/exceptions.h>
#include <tf2_eigen/tf2_eigen.h>

#include <boost/bind/bind.hpp>
#include <boost/make_shared.hpp>
#include <deque>
#include <iomanip>
#include <map>
#include <sstream>
#include <stdexcept>
#include <type_traits>
#include <utility>

#include "nodelets/transform_waits.h"

namespace tabletop
{

AnyCloud transformAnyCloud(const AnyCloud& cloud, const Eigen::Isometry3d& transform)
{
  const Eigen::Affine3f affine(transform.matrix().cast<float>());
  return std::visit(
      [&](const auto& c) -> AnyCloud
      {
        using C = std::decay_t<decltype(c)>;
        if constexpr (std::is_same_v<C, std::monostate>)
          return std::monostate{};
        else
        {
          using PointT = typename std::remove_const_t<typename C::element_type>::PointType;
          auto out = boost::make_shared<pcl::PointCloud<PointT>>();
          if (!c) return CloudConstPtr<PointT>(out);
          if constexpr (pcl::traits::has_normal_v<PointT>)
            pcl::transformPointCloudWithNormals(*c, *out, affine, true);
          else
            pcl::transformPointCloud(*c, *out, affine, true);
          // PCL copies the viewpoint unchanged; move it too, so that normals are still turned
          // towards the sensor (the crease refinement and the up-axis estimate depend on it).
          out->sensor_origin_.template head<3>() = affine * c->sensor_origin_.template head<3>();
          out->sensor_orientation_ = Eigen::Quaternionf(affine.rotation()) * c->sensor_orientation_;
          return CloudConstPtr<PointT>(out);
        }
      },
      cloud);
}

TransformGate::~TransformGate()
{
  stop();
}

void TransformGate::stop()
{
  if (waits_) waits_->stop();
}

void TransformGate::init(const ros::NodeHandle& nh, const ros::NodeHandle& pnh, const std::string& name,
                         const std::string& default_target_frame, std::shared_ptr<TfListener> tf)
{
  std::string target;
  double timeout = 0.3, cache = 30.0;
  pnh.param<std::string>("target_frame", target, default_target_frame);
  pnh.param("tf_timeout", timeout, timeout);
  pnh.param("tf_cache_time", cache, cache);
  init(nh, name, target, timeout, cache, std::move(tf));
}

void TransformGate::init(const ros::NodeHandle& nh, const std::string& name, const std::string& target_frame,
                         double timeout_s, double cache_time_s, std::shared_ptr<TfListener> tf)
{
  if (!(timeout_s >= 0.0 && timeout_s <= 10.0))
    throw std::invalid_argument("tf_timeout must be in [0, 10] s (got " + std::to_string(timeout_s) + ")");
  if (!(cache_time_s >= 1.0 && cache_time_s <= 3600.0))
    throw std::invalid_argument("tf_cache_time must be in [1, 3600] s (got " + std::to_string(cache_time_s) + ")");
  name_ = name;
  target_frame_ = target_frame;
  if (!target_frame_.empty() && target_frame_[0] == '/')
    target_frame_.erase(0, 1);  // tf2 frame ids have no leading slash
  timeout_s_ = timeout_s;
  tf_ = tf ? std::move(tf) : std::make_shared<TfListener>(nh, cache_time_s);
  waits_ = std::make_shared<TransformWaits>(tf_, nh, timeout_s);
  waits_->start();
}

bool TransformGate::checkClock()
{
  ros::Time now, from;
  std::vector<std::function<void()>> callbacks;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    // Read under the lock: a thread that waited on it would otherwise carry a time older than
    // the one recorded meanwhile, i.e. a false jump back.
    now = ros::Time::now();
    if (!clock_.jumped(now, from)) return false;
    ++resets_;
    callbacks = reset_callbacks_;
  }
  ROS_WARN_STREAM(
      name_ << ": clock jumped back from " << from << " to " << now << " (" << std::fixed << std::setprecision(3)
            << (from - now).toSec()
            << " s): the tf listener clears its buffer at the next tf message (static transforms kept; the old time "
               "line's for 2 s, for the frames still on their way)");
  for (auto& cb : callbacks) cb();
  return true;
}

void TransformGate::onReset(std::function<void()> callback)
{
  std::lock_guard<std::mutex> lock(mutex_);
  reset_callbacks_.push_back(std::move(callback));
}

void TransformGate::wait(const std::string& target, const std::string& source, const ros::Time& stamp, Done done)
{
  if (!waits_)
  {
    TfLookup r;
    r.why = "TransformGate not initialized";
    done(r);
    return;
  }
  waits_->wait(target, source, stamp, std::move(done));
}

void TransformGate::drop(const std::string& why)
{
  bool warn = false;
  uint64_t suppressed = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++dropped_;
    last_drop_ = why;
    const ros::WallTime now = ros::WallTime::now();
    if (last_warning_.isZero() || (now - last_warning_).toSec() >= 5.0)
    {
      warn = true;
      suppressed = dropped_since_warning_;
      dropped_since_warning_ = 0;
      last_warning_ = now;
    }
    else
      ++dropped_since_warning_;
  }
  if (warn)
  {
    if (suppressed > 0)
      ROS_WARN_STREAM(name_ << ": " << why << " (and " << suppressed
                            << " more frame(s) dropped since the last warning)");
    else
      ROS_WARN_STREAM(name_ << ": " << why);
  }
}

void TransformGate::apply(const CloudMessageConstPtr& msg, const LayoutRequest& layout, Deliver deliver)
{
  checkClock();
  if (!msg)
  {
    deliver(msg);
    return;
  }
  std::string source = msg->header.frame_id;
  if (!source.empty() && source[0] == '/') source.erase(0, 1);
  AnyCloud in;
  // No target, already there, or unreadable (the stage reports it as bad input): passed on as it
  // is, in its turn (through wait(), so that it does not overtake a frame still waiting).
  if (target_frame_.empty() || source == target_frame_ || !resolveCloud(*msg, layout, in).empty() || !waits_)
  {
    wait(source, source, msg->header.stamp,
         [this, msg, deliver](const TfLookup&)
         {
           {
             std::lock_guard<std::mutex> lock(mutex_);
             ++passed_;
           }
           deliver(msg);
         });
    return;
  }
  std::ostringstream stamp;
  stamp << msg->header.stamp;
  if (source.empty())
  {
    wait(source, source, msg->header.stamp,
         [this, deliver,
          text = "dropping the cloud stamped " + stamp.str() + ": it has no frame_id, cannot transform it into '" +
                 target_frame_ + "'"](const TfLookup&)
         {
           drop(text);
           deliver(nullptr);
         });
    return;
  }
  wait(target_frame_, source, msg->header.stamp,
       [this, msg, in, source, deliver, stamp = stamp.str()](const TfLookup& r)
       {
         if (!r.ok)
         {
           std::ostringstream text;
           text << "dropping the cloud stamped " << stamp << ": no transform from '" << source << "' to '"
                << target_frame_ << "' within " << timeout_s_ << " s: " << r.why;
           drop(text.str());
           deliver(nullptr);
           return;
         }
         auto out = boost::make_shared<CloudMessage>();
         out->header = msg->header;
         out->header.frame_id = target_frame_;
         out->cloud = transformAnyCloud(in, r.transform);
         {
           std::lock_guard<std::mutex> lock(mutex_);
           ++transformed_;
         }
         deliver(out);
       });
}

void TransformGate::report(diagnostic_updater::DiagnosticStatusWrapper& stat)
{
  std::lock_guard<std::mutex> lock(mutex_);
  if (dropped_ > dropped_at_last_report_)
    stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "frames dropped: no transform into the target frame");
  else
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK, target_frame_.empty() ? "no target frame" : "ok");
  dropped_at_last_report_ = dropped_;
  stat.add("target frame", target_frame_.empty() ? std::string("(input frame)") : target_frame_);
  stat.add("tf timeout (s)", timeout_s_);
  stat.add("frames transformed", transformed_);
  stat.add("frames passed through", passed_);
  stat.add("frames dropped (no transform)", dropped_);
  stat.add("tf resets (clock jumped back)", resets_);
  if (tf_) stat.add("old time line lookups (frames of a loop's end after a jump)", tf_->oldTimeLineLookups());
  stat.add("last drop", last_drop_);
}

uint64_t TransformGate::transformedCount() const
{
  std::lock_guard<std::mutex> lock(mutex_);
  return transformed_;
}

uint64_t TransformGate::droppedCount() const
{
  std::lock_guard<std::mutex> lock(mutex_);
  return dropped_;
}

uint64_t TransformGate::resetCount() const
{
  std::lock_guard<std::mutex> lock(mutex_);
  return resets_;
}

}  // namespace tabletop
