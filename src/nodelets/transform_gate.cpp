// TransformGate: tf2 frame handling shared by the nodelets that need frames (see frames.h).
#include "nodelets/transform_gate.h"

#include <pcl/common/transforms.h>
#include <pcl/type_traits.h>
#include <tf2/exceptions.h>
#include <tf2_eigen/tf2_eigen.h>

#include <boost/bind/bind.hpp>
#include <boost/make_shared.hpp>
#include <iomanip>
#include <sstream>
#include <stdexcept>
#include <type_traits>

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
  if (tf_spinner_) tf_spinner_->stop();
  tf_sub_.shutdown();
  tf_static_sub_.shutdown();
}

void TransformGate::init(const ros::NodeHandle& nh, const ros::NodeHandle& pnh, const std::string& name,
                         const std::string& default_target_frame)
{
  std::string target;
  double timeout = 0.3, cache = 30.0;
  pnh.param<std::string>("target_frame", target, default_target_frame);
  pnh.param("tf_timeout", timeout, timeout);
  pnh.param("tf_cache_time", cache, cache);
  init(nh, name, target, timeout, cache);
}

void TransformGate::init(const ros::NodeHandle& nh, const std::string& name, const std::string& target_frame,
                         double timeout_s, double cache_time_s)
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
  cache_time_s_ = cache_time_s;
  buffer_ = std::make_unique<tf2_ros::Buffer>(ros::Duration(cache_time_s));
  ros::NodeHandle tf_nh(nh);
  tf_nh.setCallbackQueue(&tf_queue_);
  // Absolute names: tf is global whatever namespace the nodelet runs in.
  tf_sub_ = tf_nh.subscribe<tf2_msgs::TFMessage>(
      "/tf", 100, boost::bind(&TransformGate::onTf, this, boost::placeholders::_1, false));
  tf_static_sub_ = tf_nh.subscribe<tf2_msgs::TFMessage>(
      "/tf_static", 100, boost::bind(&TransformGate::onTf, this, boost::placeholders::_1, true));
  tf_spinner_ = std::make_unique<ros::AsyncSpinner>(1, &tf_queue_);
  tf_spinner_->start();
}

void TransformGate::onTf(const tf2_msgs::TFMessage::ConstPtr& msg, bool is_static)
{
  checkClock();
  for (const auto& t : msg->transforms)
  {
    try
    {
      // A late transform of the old time line (after a jump) goes to the old line's buffer.
      const auto previous = is_static ? nullptr : previousFor(t.header.stamp);
      if (previous)
      {
        previous->setTransform(t, "tf (old time line)", false);
        continue;
      }
      buffer_->setTransform(t, "tf", is_static);
    }
    catch (const tf2::TransformException& e)
    {
      ROS_WARN_STREAM_THROTTLE(
          5.0, name_ << ": ignoring transform " << t.header.frame_id << " -> " << t.child_frame_id << ": " << e.what());
      continue;
    }
    std::lock_guard<std::mutex> lock(mutex_);
    if (is_static)
      statics_[t.child_frame_id] = t;
    else
    {
      const ros::WallTime now = ros::WallTime::now();
      recent_.emplace_back(now, t);
      while (!recent_.empty() && (now - recent_.front().first).toSec() > 2.0) recent_.pop_front();
    }
  }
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
  resetBuffer(from, now);
  for (auto& cb : callbacks) cb();
  return true;
}

void TransformGate::resetBuffer(const ros::Time& from, const ros::Time& to)
{
  if (!buffer_) return;
  buffer_->clear();
  std::map<std::string, geometry_msgs::TransformStamped> statics;
  std::vector<geometry_msgs::TransformStamped> kept, old_line;
  OldTimeLine window;
  window.begin(from, to);
  const ros::Time middle = window.middle();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    statics = statics_;
    // The jump is noticed when this process sees the new clock, which may come after the first
    // transforms of the new time line: keep the recent ones stamped nearer the new time than the old.
    // The others are the old time line's: clouds of it may still be on their way.
    for (const auto& entry : recent_) (entry.second.header.stamp <= middle ? kept : old_line).push_back(entry.second);
    recent_.clear();
  }
  auto previous = std::make_shared<tf2::BufferCore>(ros::Duration(cache_time_s_));
  for (const auto& entry : statics) previous->setTransform(entry.second, "tf (kept static)", true);
  for (const auto& t : old_line)
  {
    try
    {
      previous->setTransform(t, "tf (old time line)", false);
    }
    catch (const tf2::TransformException&)
    {
    }
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    previous_ = previous;
    old_line_ = window;
  }
  for (const auto& entry : statics) buffer_->setTransform(entry.second, "tf (kept static)", true);
  for (const auto& t : kept)
  {
    try
    {
      buffer_->setTransform(t, "tf (new time line)", false);
    }
    catch (const tf2::TransformException&)
    {
    }
  }
  ROS_WARN_STREAM(name_ << ": clock jumped back from " << from << " to " << to << " (" << std::fixed
                        << std::setprecision(3) << (from - to).toSec() << " s): tf buffer reset, " << statics.size()
                        << " static transform(s) kept, " << kept.size() << " transform(s) of the new time line kept, "
                        << old_line.size() << " of the old one kept apart for 2 s");
}

std::shared_ptr<tf2::BufferCore> TransformGate::previousFor(const ros::Time& stamp)
{
  const ros::Time now = ros::Time::now();
  std::lock_guard<std::mutex> lock(mutex_);
  if (!previous_) return nullptr;
  if (!old_line_.open())
  {
    previous_.reset();  // the window is over
    return nullptr;
  }
  return old_line_.contains(stamp, now) ? previous_ : nullptr;
}

void TransformGate::onReset(std::function<void()> callback)
{
  std::lock_guard<std::mutex> lock(mutex_);
  reset_callbacks_.push_back(std::move(callback));
}

bool TransformGate::lookup(const std::string& target, const std::string& source, const ros::Time& stamp,
                           Eigen::Isometry3d& out, std::string* why, bool* old_time_line)
{
  if (!buffer_)
  {
    if (why) *why = "TransformGate not initialized";
    return false;
  }
  // A cloud of the old time line still in flight after a jump: the old line's transforms.
  const std::shared_ptr<tf2::BufferCore> previous = previousFor(stamp);
  if (old_time_line) *old_time_line = previous != nullptr;
  const tf2::BufferCore& core = previous ? *previous : *buffer_;
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(timeout_s_);
  std::string error;
  while (!core.canTransform(target, source, stamp, &error))
  {
    if (ros::WallTime::now() >= deadline || !ros::ok())
    {
      if (why) *why = error;
      return false;
    }
    error.clear();
    ros::WallDuration(0.002).sleep();
  }
  try
  {
    out = tf2::transformToEigen(core.lookupTransform(target, source, stamp));
  }
  catch (const tf2::TransformException& e)
  {
    if (why) *why = e.what();
    return false;
  }
  return true;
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

CloudMessageConstPtr TransformGate::apply(const CloudMessageConstPtr& msg, const LayoutRequest& layout)
{
  checkClock();
  if (!msg) return msg;
  std::string source = msg->header.frame_id;
  if (!source.empty() && source[0] == '/') source.erase(0, 1);
  if (target_frame_.empty() || source == target_frame_)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++passed_;
    return msg;
  }
  AnyCloud in;
  if (!resolveCloud(*msg, layout, in).empty())
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++passed_;  // unreadable: the stage reports it as bad input
    return msg;
  }
  std::ostringstream stamp;
  stamp << msg->header.stamp;
  if (source.empty())
  {
    drop("dropping the cloud stamped " + stamp.str() + ": it has no frame_id, cannot transform it into '" +
         target_frame_ + "'");
    return nullptr;
  }
  Eigen::Isometry3d transform;
  std::string why;
  bool previous = false;  // of the old time line (counted)
  if (!lookup(target_frame_, source, msg->header.stamp, transform, &why, &previous))
  {
    std::ostringstream text;
    text << "dropping the cloud stamped " << stamp.str() << ": no transform from '" << source << "' to '"
         << target_frame_ << "' within " << timeout_s_ << " s: " << why;
    drop(text.str());
    return nullptr;
  }
  auto out = boost::make_shared<CloudMessage>();
  out->header = msg->header;
  out->header.frame_id = target_frame_;
  out->cloud = transformAnyCloud(in, transform);
  std::lock_guard<std::mutex> lock(mutex_);
  ++transformed_;
  if (previous) ++previous_transformed_;
  return out;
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
  stat.add("frames of the old time line transformed after a jump", previous_transformed_);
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
