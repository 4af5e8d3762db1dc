/**
 * \file ros_wait.h
 * \brief Test helpers of the rostest clients: collectors that wait (with a timeout) for a message
 * with a given stamp, a scene publisher that knows its subscribers, and the warm-up that waits
 * until every pipeline answers. Every wait is on a message; nothing sleeps and polls.
 */
#pragma once

#include <dynamic_reconfigure/Config.h>
#include <dynamic_reconfigure/Reconfigure.h>
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <tabletop_segmentation/ObjectArray.h>
#include <visualization_msgs/MarkerArray.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <limits>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace tabletop_test
{
namespace ros_wait
{
using tabletop_segmentation::ObjectArray;

// The stamp of the nanosecond test: pcl::PCLHeader would turn it into ...408474000.
const ros::Time kStamp(1797133225, 408474291);

template <class M>
ros::Time stampOf(const M& m)
{
  return m.header.stamp;
}
template <>
inline ros::Time stampOf(const dynamic_reconfigure::Config&)
{
  return ros::Time();
}
template <>
inline ros::Time stampOf(const visualization_msgs::MarkerArray& m)
{
  return m.markers.empty() ? ros::Time() : m.markers.front().header.stamp;
}

/// Anything that can tell whether a frame with a stamp reached it (for the warm-up).
struct Seen
{
  virtual ~Seen() = default;
  virtual bool seen(const ros::Time& stamp, double timeout) = 0;
};

/// Collects the messages of one topic; waitFor() blocks (with a timeout) until one with the stamp arrived.
template <class M>
class Collector : public Seen
{
public:
  bool seen(const ros::Time& stamp, double timeout) override { return waitFor(stamp, timeout) != nullptr; }
  Collector(ros::NodeHandle& nh, const std::string& topic) : topic_(topic)
  {
    sub_ = nh.subscribe(topic, 100, &Collector::callback, this);
  }
  boost::shared_ptr<const M> waitFor(const ros::Time& stamp, double timeout = 30.0)
  {
    return waitMatch([&](const M& m) { return stampOf(m) == stamp; }, timeout);
  }
  /// The first message (received so far or within the timeout) for which pred is true, or null.
  template <class Pred>
  boost::shared_ptr<const M> waitMatch(Pred pred, double timeout)
  {
    std::unique_lock<std::mutex> lock(mutex_);
    boost::shared_ptr<const M> found;
    cv_.wait_for(lock, std::chrono::duration<double>(timeout),
                 [&]
                 {
                   for (const auto& m : msgs_)
                     if (pred(*m))
                     {
                       found = m;
                       return true;
                     }
                   return false;
                 });
    return found;
  }
  /// Number of messages with this stamp received so far.
  int count(const ros::Time& stamp)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return int(std::count_if(msgs_.begin(), msgs_.end(), [&](const auto& m) { return stampOf(*m) == stamp; }));
  }
  void shutdown() { sub_.shutdown(); }
  const std::string& topic() const { return topic_; }

private:
  void callback(const boost::shared_ptr<const M>& m)
  {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      msgs_.push_back(m);
    }
    cv_.notify_all();
  }
  std::string topic_;
  ros::Subscriber sub_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<boost::shared_ptr<const M>> msgs_;
};

/// Publishes test clouds and knows when its topic got / lost subscribers.
class ScenePublisher
{
public:
  explicit ScenePublisher(ros::NodeHandle& nh, const std::string& topic)
  {
    pub_ = nh.advertise<sensor_msgs::PointCloud2>(
        topic, 20, [this](const ros::SingleSubscriberPublisher&) { changed(); },
        [this](const ros::SingleSubscriberPublisher&) { changed(); });
  }
  void publish(sensor_msgs::PointCloud2 cloud, const ros::Time& stamp)
  {
    cloud.header.stamp = stamp;
    pub_.publish(cloud);
  }
  /// Waits until the topic has (at least / exactly) n subscribers.
  bool waitSubscribers(std::size_t n, double timeout, bool exactly = false)
  {
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_for(lock, std::chrono::duration<double>(timeout),
                        [&] { return exactly ? pub_.getNumSubscribers() == n : pub_.getNumSubscribers() >= n; });
  }
  /// True when the subscriber count changes within `timeout` (the lazy test's negative check).
  bool waitChange(double timeout)
  {
    std::unique_lock<std::mutex> lock(mutex_);
    const int before = changes_;
    return cv_.wait_for(lock, std::chrono::duration<double>(timeout), [&] { return changes_ != before; });
  }
  std::size_t subscribers() const { return pub_.getNumSubscribers(); }

private:
  void changed()
  {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++changes_;
    }
    cv_.notify_all();
  }
  ros::Publisher pub_;
  std::mutex mutex_;
  std::condition_variable cv_;
  int changes_ = 0;
};

inline std::vector<std::string> prefixes()
{
  std::vector<std::string> p;
  ros::NodeHandle("~").getParam("prefixes", p);
  return p;
}

inline std::string inputTopic()
{
  std::string t;
  ros::NodeHandle("~").param<std::string>("input", t, "/scene/points");
  return t;
}

/// Publishes warm-up frames (stamps 1001, 1002, ...) until every watched topic got one: from then on
/// the pipelines are connected end to end (and so are the test's own subscriptions), and each
/// further frame must give exactly one result on each.
inline void warmUpAll(ScenePublisher& pub, const std::vector<Seen*>& watched, const sensor_msgs::PointCloud2& cloud)
{
  for (int attempt = 1; attempt <= 30; ++attempt)
  {
    const ros::Time stamp(1000 + attempt, 0);
    pub.publish(cloud, stamp);
    bool all = true;
    for (Seen* c : watched) all = all && c->seen(stamp, 2.0);
    if (all) return;
  }
  FAIL() << "the pipelines never answered a warm-up frame";
}

template <class... Lists>
void warmUp(ScenePublisher& pub, const sensor_msgs::PointCloud2& cloud, Lists&... lists)
{
  std::vector<Seen*> watched;
  auto add = [&](auto& list)
  {
    for (auto& c : list) watched.push_back(c.get());
  };
  (add(lists), ...);
  warmUpAll(pub, watched, cloud);
}

inline void warmUp(ScenePublisher& pub, std::vector<std::unique_ptr<Collector<ObjectArray>>>& objects,
                   const sensor_msgs::PointCloud2& cloud)
{
  warmUp(pub, cloud, objects);
}

/// Sets one double parameter through a node's dynamic_reconfigure service; *applied gets the
/// configuration the server answers with (the previous one when it refused the value).
inline bool reconfigure(const std::string& node, const std::string& name, double value,
                        dynamic_reconfigure::Config* applied)
{
  dynamic_reconfigure::Reconfigure srv;
  dynamic_reconfigure::DoubleParameter d;
  d.name = name;
  d.value = value;
  srv.request.config.doubles.push_back(d);
  if (!ros::service::waitForService(node + "/set_parameters", ros::Duration(20.0))) return false;
  if (!ros::service::call(node + "/set_parameters", srv)) return false;
  if (applied) *applied = srv.response.config;
  return true;
}

/// A double of a reconfigure configuration (NaN when absent).
inline double configValue(const dynamic_reconfigure::Config& c, const std::string& name)
{
  for (const auto& d : c.doubles)
    if (d.name == name) return d.value;
  return std::numeric_limits<double>::quiet_NaN();
}

}  // namespace ros_wait
}  // namespace tabletop_test
