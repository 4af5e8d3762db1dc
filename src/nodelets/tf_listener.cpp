#include "nodelets/tf_listener.h"

#include <tf2/exceptions.h>

#include <vector>

namespace tabletop
{

namespace
{
/// How long the old time line's transforms are kept (wall), and how far back (wall) they are copied
/// at a jump: the frames still on their way at the jump are at most this late.
constexpr double kOldTimeLineS = 2.0;
}  // namespace

TfListener::TfListener(const ros::NodeHandle& nh, double cache_time_s)
    : buffer(ros::Duration(cache_time_s)), nh_(nh), cache_time_s_(cache_time_s)
{
  buffer.setUsingDedicatedThread(true);
  auto subscribe = [this](const std::string& topic, bool is_static)
  {
    ros::SubscribeOptions ops;
    ops.initByFullCallbackType<const ros::MessageEvent<const tf2_msgs::TFMessage>&>(
        topic, 100,
        [this, is_static](const ros::MessageEvent<const tf2_msgs::TFMessage>& e) { onMessage(e, is_static); });
    ops.callback_queue = &queue_;
    ops.transport_hints = ros::TransportHints().tcpNoDelay();
    return nh_.subscribe(ops);
  };
  tf_sub_ = subscribe("/tf", false);
  static_sub_ = subscribe("/tf_static", true);
  thread_ = std::thread([this] { spin(); });
}

TfListener::~TfListener()
{
  running_ = false;
  if (thread_.joinable()) thread_.join();
  tf_sub_.shutdown();
  static_sub_.shutdown();
}

void TfListener::spin()
{
  while (running_ && nh_.ok()) queue_.callAvailable(ros::WallDuration(0.01));
}

void TfListener::onMessage(const ros::MessageEvent<const tf2_msgs::TFMessage>& event, bool is_static)
{
  const tf2_msgs::TFMessage& msg = *event.getConstMessage();
  const std::string authority = event.getPublisherName();
  bool clear = false;
  std::vector<const geometry_msgs::TransformStamped*> current;
  current.reserve(msg.transforms.size());
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const ros::Time now = ros::Time::now();
    const ros::WallTime wall = ros::WallTime::now();
    const bool sim_time = ros::Time::isSimTime();
    ros::Time from;
    if (clock_.jumped(now, from))
    {
      // The old time line's transforms of the last kOldTimeLineS, with the static ones, into a
      // buffer of their own, before the buffer is cleared for the new time line.
      old_line_.begin(from, now);
      auto old = std::make_shared<tf2::BufferCore>(ros::Duration(cache_time_s_));
      for (const auto& s : statics_) old->setTransform(s.second.first, s.second.second, true);
      for (const Recent& r : recent_)
        if (r.transform.header.stamp > old_line_.middle() && (wall - r.received).toSec() <= kOldTimeLineS)
          old->setTransform(r.transform, r.authority, false);
      old_ = std::move(old);
      recent_.clear();
      clear = true;
    }
    else if (old_ && !old_line_.open())
      old_.reset();
    while (!recent_.empty() && (wall - recent_.front().received).toSec() > kOldTimeLineS) recent_.pop_front();
    for (const geometry_msgs::TransformStamped& t : msg.transforms)
    {
      if (is_static)
      {
        statics_[t.child_frame_id] = {t, authority};
        if (old_) old_->setTransform(t, authority, true);
        current.push_back(&t);
      }
      else if (old_ && old_line_.contains(t.header.stamp, now))
        old_->setTransform(t, authority, false);  // late, of the old time line
      else
      {
        // Only a simulated clock jumps back in practice (a looping bag); with wall time the copies
        // would only cost.
        if (sim_time) recent_.push_back(Recent{wall, t, authority});
        current.push_back(&t);
      }
    }
  }
  // Outside the lock: storing a transform runs tf2's transformable callbacks (the gates' waits),
  // which may look up the old time line.
  if (clear)
  {
    buffer.clear();  // static transforms survive (tf2's StaticCache ignores clear())
    ++clears_;
  }
  for (const geometry_msgs::TransformStamped* t : current)
  {
    try
    {
      buffer.setTransform(*t, authority, is_static);
    }
    catch (const tf2::TransformException& ex)
    {
      ROS_ERROR_STREAM_THROTTLE(5.0, "tf listener: transform from " << authority << " rejected: " << ex.what());
    }
  }
}

bool TfListener::lookupOldTimeLine(const std::string& target, const std::string& source, const ros::Time& stamp,
                                   geometry_msgs::TransformStamped& out)
{
  std::shared_ptr<tf2::BufferCore> old;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!old_ || !old_line_.contains(stamp, ros::Time::now())) return false;
    old = old_;
  }
  try
  {
    out = old->lookupTransform(target, source, stamp);
  }
  catch (const tf2::TransformException&)
  {
    return false;
  }
  ++old_lookups_;
  return true;
}

}  // namespace tabletop
