// rostests of the frames area: generated bags (tabletop_make_bag, at build time) replayed with
// rosbag play -clock through launch/replay.launch; the test case is chosen per .test file with
// --gtest_filter. Every wait is bounded (wall time) and every case asserts on content.
#include <diagnostic_msgs/DiagnosticArray.h>
#include <gtest/gtest.h>
#include <pcl/common/transforms.h>
#include <pcl_conversions/pcl_conversions.h>
#include <ros/master.h>
#include <ros/network.h>
#include <ros/ros.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <rosgraph_msgs/Clock.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <std_srvs/Empty.h>
#include <std_srvs/SetBool.h>
#include <std_srvs/Trigger.h>
#include <tabletop_segmentation/ObjectArray.h>
#include <tabletop_segmentation/Table.h>
#include <tabletop_segmentation/params.h>
#include <tabletop_segmentation/pipeline.h>
#include <tabletop_segmentation/stages.h>
#include <tf2_msgs/TFMessage.h>
#include <tf2_ros/transform_listener.h>
#include <xmlrpcpp/XmlRpcClient.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

namespace
{

struct Truth
{
  struct Frame
  {
    int index = 0;
    ros::Time stamp;
    bool tf = true;
  };
  struct Visible
  {
    int frame = 0;
    uint32_t label = 0;
    int points = 0;
    Eigen::Vector3d centroid;
  };
  struct Object
  {
    uint32_t label = 0;
    std::string shape;
    Eigen::Vector3d center, dims;
  };
  double table_height = 0;
  std::vector<Frame> frames;
  std::vector<Visible> visible;
  std::vector<Object> objects;

  int frameOf(const ros::Time& stamp) const
  {
    for (const auto& f : frames)
      if (f.stamp == stamp) return f.index;
    return -1;
  }
};

Truth loadTruth(const std::string& path)
{
  Truth t;
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << "cannot read " << path;
  std::string line;
  while (std::getline(in, line))
  {
    std::istringstream s(line);
    std::string kind;
    s >> kind;
    if (kind == "table")
      s >> t.table_height;
    else if (kind == "object")
    {
      Truth::Object o;
      s >> o.label >> o.shape >> o.center.x() >> o.center.y() >> o.center.z() >> o.dims.x() >> o.dims.y() >> o.dims.z();
      t.objects.push_back(o);
    }
    else if (kind == "frame")
    {
      Truth::Frame f;
      uint32_t sec = 0, nsec = 0;
      int tf = 0;
      s >> f.index >> sec >> nsec >> tf;
      f.stamp = ros::Time(sec, nsec);
      f.tf = tf != 0;
      t.frames.push_back(f);
    }
    else if (kind == "visible")
    {
      Truth::Visible v;
      s >> v.frame >> v.label >> v.points >> v.centroid.x() >> v.centroid.y() >> v.centroid.z();
      t.visible.push_back(v);
    }
  }
  return t;
}

/// Every message any collector of this test receives wakes the waits (waitFor), so that a wait on
/// messages ends when they arrive instead of at the next poll.
struct Events
{
  std::mutex mutex;
  std::condition_variable cv;
  uint64_t count = 0;
  void notify()
  {
    {
      std::lock_guard<std::mutex> lock(mutex);
      ++count;
    }
    cv.notify_all();
  }
};
Events& events()
{
  static Events e;
  return e;
}

template <class M>
class Collector
{
public:
  void start(ros::NodeHandle& nh, const std::string& topic)
  {
    sub_ = nh.subscribe<M>(topic, 100,
                           [this](const boost::shared_ptr<const M>& msg)
                           {
                             {
                               std::lock_guard<std::mutex> lock(mutex_);
                               msgs_.push_back(msg);
                             }
                             events().notify();
                           });
  }
  std::vector<boost::shared_ptr<const M>> get()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return msgs_;
  }
  std::size_t size()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return msgs_.size();
  }
  /// Publishers this subscription is connected to.
  uint32_t publishers() const { return sub_.getNumPublishers(); }

private:
  std::mutex mutex_;
  std::vector<boost::shared_ptr<const M>> msgs_;
  ros::Subscriber sub_;
};

/// Latest value of every (status name, key) seen on /diagnostics.
class Diagnostics
{
public:
  void start(ros::NodeHandle& nh)
  {
    sub_ = nh.subscribe<diagnostic_msgs::DiagnosticArray>("/diagnostics", 100,
                                                          [this](const diagnostic_msgs::DiagnosticArray::ConstPtr& msg)
                                                          {
                                                            {
                                                              std::lock_guard<std::mutex> lock(mutex_);
                                                              for (const auto& status : msg->status)
                                                              {
                                                                stamps_[status.name] = msg->header.stamp;
                                                                for (const auto& kv : status.values)
                                                                  values_[status.name][kv.key] = kv.value;
                                                              }
                                                            }
                                                            events().notify();
                                                          });
  }
  /// Value of `key` in the first status whose name contains every part of `name_parts`; -1 if none.
  long number(const std::vector<std::string>& name_parts, const std::string& key)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& status : values_)
    {
      bool all = true;
      for (const auto& part : name_parts) all = all && status.first.find(part) != std::string::npos;
      auto it = status.second.find(key);
      if (all && it != status.second.end()) return std::atol(it->second.c_str());
    }
    return -1;
  }

  /// The stamp of the last report of the first status whose name contains every part of
  /// `name_parts` (the reporting node's ros::Time::now() when it published); zero if none.
  ros::Time stamp(const std::vector<std::string>& name_parts)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& status : stamps_)
    {
      bool all = true;
      for (const auto& part : name_parts) all = all && status.first.find(part) != std::string::npos;
      if (all) return status.second;
    }
    return ros::Time();
  }

private:
  std::mutex mutex_;
  std::map<std::string, std::map<std::string, std::string>> values_;
  std::map<std::string, ros::Time> stamps_;
  ros::Subscriber sub_;
};

/// Waits until done() holds: woken by every message the test's collectors receive. Conditions on the
/// graph (publisher and subscriber counts) have no event in roscpp's subscriber API, so the wait also
/// wakes every 100 ms to look at them again.
bool waitFor(const std::function<bool()>& done, double wall_seconds)
{
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                          std::chrono::duration<double>(wall_seconds));
  Events& e = events();
  std::unique_lock<std::mutex> lock(e.mutex);
  while (ros::ok())
  {
    lock.unlock();
    const bool ok = done();
    lock.lock();
    if (ok) return true;
    const auto now = std::chrono::steady_clock::now();
    if (now >= end) break;
    const uint64_t seen = e.count;
    e.cv.wait_until(lock, std::min<std::chrono::steady_clock::time_point>(end, now + std::chrono::milliseconds(100)),
                    [&] { return e.count != seen; });
  }
  lock.unlock();
  return done();
}

/// Labelled points of a ~labels cloud: per label, its points.
std::map<uint32_t, std::vector<Eigen::Vector3d>> segments(const sensor_msgs::PointCloud2& cloud)
{
  std::map<uint32_t, std::vector<Eigen::Vector3d>> out;
  if (cloud.width * cloud.height == 0) return out;
  sensor_msgs::PointCloud2ConstIterator<float> x(cloud, "x"), y(cloud, "y"), z(cloud, "z");
  sensor_msgs::PointCloud2ConstIterator<uint32_t> label(cloud, "label");
  for (; x != x.end(); ++x, ++y, ++z, ++label)
    if (*label != 0 && std::isfinite(*x)) out[*label].emplace_back(*x, *y, *z);
  return out;
}

Eigen::Vector3d mean(const std::vector<Eigen::Vector3d>& points)
{
  Eigen::Vector3d s = Eigen::Vector3d::Zero();
  for (const auto& p : points) s += p;
  return points.empty() ? s : Eigen::Vector3d(s / static_cast<double>(points.size()));
}

std::size_t occupiedVoxels(const std::vector<Eigen::Vector3d>& points, double leaf)
{
  std::set<std::tuple<long, long, long>> cells;
  for (const auto& p : points)
    cells.emplace(std::lround(std::floor(p.x() / leaf)), std::lround(std::floor(p.y() / leaf)),
                  std::lround(std::floor(p.z() / leaf)));
  return cells.size();
}

template <class C>
std::string stampsOf(C& collector)
{
  std::ostringstream out;
  for (const auto& m : collector.get()) out << m->header.stamp << " ";
  return out.str();
}

Eigen::Isometry3d toEigen(const geometry_msgs::TransformStamped& t)
{
  const auto& q = t.transform.rotation;
  const auto& p = t.transform.translation;
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = Eigen::Quaterniond(q.w, q.x, q.y, q.z).normalized().toRotationMatrix();
  out.translation() = Eigen::Vector3d(p.x, p.y, p.z);
  return out;
}

/// Index of the truth object whose center is nearest (in the table plane) to `c`, or -1 beyond `max_xy`.
int nearestObject(const Truth& truth, const Eigen::Vector3d& c, double max_xy)
{
  int best = -1;
  double best_d = max_xy;
  for (std::size_t i = 0; i < truth.objects.size(); ++i)
  {
    const double d = (truth.objects[i].center - c).head<2>().norm();
    if (d < best_d)
    {
      best_d = d;
      best = static_cast<int>(i);
    }
  }
  return best;
}

/// Number of nodes subscribed to `topic` (from the master's system state; -1 if it cannot be asked).
int subscriberCount(const std::string& topic)
{
  XmlRpc::XmlRpcValue request, response, payload;
  request[0] = ros::this_node::getName();
  if (!ros::master::execute("getSystemState", request, response, payload, false)) return -1;
  if (payload.getType() != XmlRpc::XmlRpcValue::TypeArray || payload.size() < 2) return -1;
  XmlRpc::XmlRpcValue& subscribers = payload[1];
  for (int i = 0; i < subscribers.size(); ++i)
    if (std::string(subscribers[i][0]) == topic) return subscribers[i][1].size();
  return 0;
}

/// True when `node` has a live connection from a publisher of `topic` (the node's own account, its
/// slave API's getBusInfo): messages published from then on reach it.
bool inboundConnected(const std::string& node, const std::string& topic)
{
  XmlRpc::XmlRpcValue request, response, payload;
  request[0] = ros::this_node::getName();
  request[1] = node;
  if (!ros::master::execute("lookupNode", request, response, payload, false)) return false;
  std::string host;
  uint32_t port = 0;
  if (!ros::network::splitURI(std::string(payload), host, port)) return false;
  XmlRpc::XmlRpcClient client(host.c_str(), int(port), "/");
  XmlRpc::XmlRpcValue args, result;
  args[0] = ros::this_node::getName();
  if (!client.execute("getBusInfo", args, result) || result.getType() != XmlRpc::XmlRpcValue::TypeArray ||
      result.size() < 3)
    return false;
  // One entry per connection: [id, peer, direction, transport, topic, connected, ...].
  XmlRpc::XmlRpcValue& info = result[2];
  for (int i = 0; i < info.size(); ++i)
  {
    XmlRpc::XmlRpcValue& c = info[i];
    if (c.size() < 5 || std::string(c[2]) != "i" || std::string(c[4]) != topic) continue;
    if (c.size() < 6 || c[5].getType() != XmlRpc::XmlRpcValue::TypeBoolean || bool(c[5])) return true;
  }
  return false;
}

/// The clouds and transforms of a bag, composed here without tf2: the reference for the frames.
struct BagContents
{
  std::map<ros::Time, sensor_msgs::PointCloud2::ConstPtr> clouds;
  std::map<ros::Time, Eigen::Isometry3d> base_link;  // base <- camera link, per stamp
  Eigen::Isometry3d link_optical = Eigen::Isometry3d::Identity();

  /// base <- optical frame at `stamp` (identity when the bag has no transform then).
  Eigen::Isometry3d baseOptical(const ros::Time& stamp) const
  {
    auto it = base_link.find(stamp);
    return it == base_link.end() ? Eigen::Isometry3d::Identity() : Eigen::Isometry3d(it->second * link_optical);
  }
};

BagContents readBag(const std::string& path)
{
  BagContents out;
  rosbag::Bag bag(path);
  for (const rosbag::MessageInstance& m : rosbag::View(bag))
  {
    if (auto pc = m.instantiate<sensor_msgs::PointCloud2>()) out.clouds[pc->header.stamp] = pc;
    if (auto tf = m.instantiate<tf2_msgs::TFMessage>())
      for (const auto& t : tf->transforms)
      {
        if (m.getTopic() == "/tf_static")
          out.link_optical = toEigen(t);
        else
          out.base_link[t.header.stamp] = toEigen(t);
      }
  }
  return out;
}

class Replay : public ::testing::Test
{
protected:
  Replay() : listener_(tf_buffer_, nh_) {}

  std::string bagDir()
  {
    std::string dir;
    pnh_.param<std::string>("bag_dir", dir, "");
    return dir;
  }

  ros::NodeHandle nh_, pnh_{"~"};
  // The test listens to /tf and /tf_static too, so that rosbag play --wait-for-subscribers starts
  // once everyone, this test included, is connected.
  tf2_ros::Buffer tf_buffer_;
  tf2_ros::TransformListener listener_;
};

// Static camera, pipeline in the cloud's frame: per frame, the objects equal the offline
// pipeline's on the very same clouds (read back from the bag).
TEST_F(Replay, StaticCameraMatchesOffline)
{
  const Truth truth = loadTruth(bagDir() + "/static.truth");
  ASSERT_GE(truth.frames.size(), 3u);
  Collector<tabletop_segmentation::ObjectArray> objects;
  objects.start(nh_, "/tabletop/objects");
  ASSERT_TRUE(waitFor([&] { return objects.size() >= truth.frames.size(); }, 150.0))
      << "got " << objects.size() << " of " << truth.frames.size() << " results";

  std::map<ros::Time, sensor_msgs::PointCloud2::ConstPtr> clouds;
  rosbag::Bag bag(bagDir() + "/static.bag");
  for (const rosbag::MessageInstance& m : rosbag::View(bag, rosbag::TopicQuery("/camera/depth_registered/points")))
    if (auto pc = m.instantiate<sensor_msgs::PointCloud2>()) clouds[pc->header.stamp] = pc;
  ASSERT_EQ(clouds.size(), truth.frames.size());

  const tabletop::TabletopPipeline pipeline(tabletop::loadParamsYaml(TABLETOP_SOURCE_DIR "/config/tabletop.yaml"));
  std::set<ros::Time> seen;
  for (const auto& msg : objects.get())
  {
    SCOPED_TRACE("stamp " + std::to_string(msg->header.stamp.toSec()));
    EXPECT_EQ(msg->header.frame_id, "camera_rgb_optical_frame");
    ASSERT_TRUE(clouds.count(msg->header.stamp)) << "result for a stamp that is not in the bag";
    EXPECT_TRUE(seen.insert(msg->header.stamp).second) << "two results for one frame";
    pcl::PointCloud<pcl::PointXYZRGB> cloud;
    pcl::fromROSMsg(*clouds[msg->header.stamp], cloud);
    tabletop::PipelineResult<pcl::PointXYZRGB> offline;
    pipeline.process(cloud, offline);
    EXPECT_EQ(msg->status, offline.status);
    EXPECT_GE(offline.objects.size(), 2u);  // the scene has objects: the comparison is not vacuous
    ASSERT_EQ(msg->objects.size(), offline.objects.size());
    for (std::size_t i = 0; i < offline.objects.size(); ++i)
    {
      const auto& c = msg->objects[i].centroid;
      const Eigen::Vector3f& e = offline.objects[i].centroid;
      EXPECT_NEAR(c.x, e.x(), 1e-3);
      EXPECT_NEAR(c.y, e.y(), 1e-3);
      EXPECT_NEAR(c.z, e.z(), 1e-3);
      EXPECT_EQ(msg->objects[i].point_count, offline.objects[i].point_count);
      EXPECT_EQ(msg->objects[i].centroid_stamped.header.frame_id, "camera_rgb_optical_frame");
    }
  }
  EXPECT_EQ(seen.size(), truth.frames.size());
}

// Moving camera, pipeline in base_link: table normal = base z, centroids in the base frame,
// and the fused cloud of 3 views covers more of each object than any single view.
TEST_F(Replay, MovingCameraInBaseFrame)
{
  const Truth truth = loadTruth(bagDir() + "/moving.truth");
  ASSERT_GE(truth.frames.size(), 6u);
  const ros::Time last = truth.frames.back().stamp;
  Collector<tabletop_segmentation::ObjectArray> objects, fused_objects;
  Collector<sensor_msgs::PointCloud2> labels, fused_labels, fused_cloud;
  objects.start(nh_, "/tabletop/objects");
  labels.start(nh_, "/tabletop/labels");
  fused_objects.start(nh_, "/tabletop/fused_segmentation/objects");
  fused_labels.start(nh_, "/tabletop/fused_segmentation/labels");
  fused_cloud.start(nh_, "/tabletop/accumulator/output");
  bool unpause = false;
  pnh_.param("unpause", unpause, false);
  if (unpause)
  {
    // The bag starts paused (the lazy chain subscribes stage by stage once this test listens):
    // play it when every output of the test is connected.
    ASSERT_TRUE(waitFor(
        [&]
        {
          return objects.publishers() > 0 && labels.publishers() > 0 && fused_objects.publishers() > 0 &&
                 fused_labels.publishers() > 0 && fused_cloud.publishers() > 0;
        },
        60.0));
    // The lazy chain subscribes stage by stage, from its outputs back to the transformer in front: once
    // the transformer reports its input subscribed, every stage is; the manager's connection to the
    // bag's publisher (the accumulator's, not lazy) is shared by every subscription in the process.
    Diagnostics diagnostics;
    diagnostics.start(nh_);
    ASSERT_TRUE(waitFor(
        [&]
        {
          return diagnostics.number({"tabletop/transformer: input"}, "subscribed") == 1 &&
                 inboundConnected("/tabletop/manager", "/camera/depth_registered/points");
        },
        60.0))
        << "the chain did not subscribe to the bag's clouds";
    ASSERT_TRUE(ros::service::waitForService("/player/pause_playback", ros::Duration(30.0)));
    std_srvs::SetBool play;
    play.request.data = false;
    ASSERT_TRUE(ros::service::call("/player/pause_playback", play)) << play.response.message;
  }
  auto hasStamp = [&](auto& collector, const ros::Time& stamp)
  {
    for (const auto& m : collector.get())
      if (m->header.stamp == stamp) return true;
    return false;
  };
  ASSERT_TRUE(waitFor(
      [&]
      {
        return objects.size() >= truth.frames.size() && labels.size() >= truth.frames.size() &&
               hasStamp(fused_labels, last) && hasStamp(fused_objects, last) && hasStamp(fused_cloud, last);
      },
      150.0))
      << "per view: " << objects.size() << " results (" << stampsOf(objects) << "), " << labels.size()
      << " label clouds; fused: " << fused_objects.size() << " results, " << fused_labels.size() << " label clouds";

  const BagContents bag = readBag(bagDir() + "/moving.bag");
  const auto& clouds = bag.clouds;
  const auto& base_link = bag.base_link;
  const Eigen::Isometry3d& link_optical = bag.link_optical;
  tabletop::PipelineParams params = tabletop::loadParamsYaml(TABLETOP_SOURCE_DIR "/config/tabletop.yaml");
  params.plane.axis_mode = "fixed";
  params.plane.axis_x = 0.0;
  params.plane.axis_y = 0.0;
  params.plane.axis_z = 1.0;
  const tabletop::TabletopPipeline pipeline(params);

  // Per view: frame, table against the truth, objects against the offline pipeline on the cloud
  // transformed with the bag's own transforms, and inside their true objects.
  // Per true object, the centroid of everything the pipeline found inside it (all pieces, point-weighted).
  auto objectCentroids = [&](const tabletop_segmentation::ObjectArray& msg)
  {
    std::map<int, std::pair<Eigen::Vector3d, double>> sums;
    for (const auto& o : msg.objects)
    {
      const Eigen::Vector3d c(o.centroid.x, o.centroid.y, o.centroid.z);
      const int k = nearestObject(truth, c, 1.0);
      if (k < 0) continue;
      const auto& t = truth.objects[static_cast<std::size_t>(k)];
      if ((t.center - c).head<2>().norm() > 0.5 * t.dims.head<2>().norm() + 0.01) continue;
      auto it = sums.find(k);
      if (it == sums.end()) it = sums.emplace(k, std::make_pair(Eigen::Vector3d::Zero().eval(), 0.0)).first;
      it->second.first += c * static_cast<double>(o.point_count);
      it->second.second += o.point_count;
    }
    std::map<int, Eigen::Vector3d> out;
    for (const auto& entry : sums)
      if (entry.second.second > 0) out[entry.first] = entry.second.first / entry.second.second;
    return out;
  };
  std::map<int, std::vector<Eigen::Vector3d>> per_object;  // truth object index -> its measured centroid per view
  double worst_angle = 0, worst_offline = 0;
  int inside = 0, outside = 0;
  for (const auto& msg : objects.get())
  {
    const int frame = truth.frameOf(msg->header.stamp);
    SCOPED_TRACE("frame " + std::to_string(frame));
    ASSERT_GE(frame, 0);
    EXPECT_EQ(msg->header.frame_id, "base_link");
    ASSERT_TRUE(msg->table.found) << msg->status;
    const Eigen::Vector3d n(msg->table.coefficients[0], msg->table.coefficients[1], msg->table.coefficients[2]);
    const double angle = std::acos(std::min(1.0, n.normalized().z())) * 180.0 / M_PI;
    worst_angle = std::max(worst_angle, angle);
    EXPECT_LT(angle, 1.0) << "table normal " << n.transpose() << " vs base z";
    // The plane stage used base_link's z as its fixed up axis (tabletop.launch / replay.launch set it).
    EXPECT_EQ(msg->table.axis_source, "fixed");
    EXPECT_NEAR(msg->table.axis_used.z, 1.0, 1e-6);
    EXPECT_EQ(msg->table.header.frame_id, "base_link");
    EXPECT_NEAR(-msg->table.coefficients[3] / n.norm(), truth.table_height, 0.01);

    ASSERT_TRUE(clouds.count(msg->header.stamp) && base_link.count(msg->header.stamp));
    pcl::PointCloud<pcl::PointXYZRGB> camera, base;
    pcl::fromROSMsg(*clouds.at(msg->header.stamp), camera);
    const Eigen::Isometry3d base_optical = base_link.at(msg->header.stamp) * link_optical;
    pcl::transformPointCloud(camera, base, Eigen::Affine3f(base_optical.matrix().cast<float>()), true);
    // The viewpoint moves with the cloud (as the pipeline's transform does): normals face the camera.
    base.sensor_origin_.head<3>() = base_optical.translation().cast<float>();
    tabletop::PipelineResult<pcl::PointXYZRGB> offline;
    pipeline.process(base, offline);
    EXPECT_GE(offline.objects.size(), 3u);
    ASSERT_EQ(msg->objects.size(), offline.objects.size());
    for (std::size_t i = 0; i < offline.objects.size(); ++i)
    {
      const auto& o = msg->objects[i];
      EXPECT_EQ(o.centroid_stamped.header.frame_id, "base_link");
      const Eigen::Vector3d c(o.centroid.x, o.centroid.y, o.centroid.z);
      const double d = (c - offline.objects[i].centroid.cast<double>()).norm();
      worst_offline = std::max(worst_offline, d);
      EXPECT_LT(d, 0.002) << "object " << i;
      // Inside its true object: in the table plane within the object's footprint, between the table and its top.
      const int k = nearestObject(truth, c, 1.0);
      ASSERT_GE(k, 0);
      const auto& t = truth.objects[static_cast<std::size_t>(k)];
      const double reach = 0.5 * t.dims.head<2>().norm() + 0.01;
      if ((t.center - c).head<2>().norm() <= reach && c.z() > truth.table_height &&
          c.z() < t.center.z() + 0.5 * t.dims.z() + 0.01)
        ++inside;
      else
        ++outside;
    }
    for (const auto& entry : objectCentroids(*msg)) per_object[entry.first].push_back(entry.second);
  }
  EXPECT_GE(inside, 3 * static_cast<int>(truth.frames.size()));
  EXPECT_LE(outside, inside / 10) << outside << " measured objects are not inside any true object";
  double worst_spread = 0;
  for (const auto& entry : per_object)
  {
    double spread = 0;
    for (const auto& a : entry.second)
      for (const auto& b : entry.second) spread = std::max(spread, (a - b).norm());
    worst_spread = std::max(worst_spread, spread);
    std::cout << "object " << truth.objects[static_cast<std::size_t>(entry.first)].label
              << ": centroid in base_link over " << entry.second.size() << " views spreads " << spread << " m\n";
  }
  std::cout << "per view: worst table normal angle " << worst_angle << " deg, worst centroid difference to the offline "
            << "pipeline on the bag-transformed cloud " << worst_offline << " m, inside " << inside << ", outside "
            << outside << ", worst spread across views " << worst_spread << " m, " << objects.size() << " results with "
            << inside + outside << " objects for " << truth.objects.size() << " true objects\n";

  // Per view, each true object's oriented box (its footprint's minimum-area rectangle, z from the
  // table to the top; tabletop::computeObjects) of all its pieces, in base_link: the box spans the
  // footprint (seen from above, the top face shows all of it), so its center does not depend on
  // the view, unlike the mean of the visible points (each view sees other sides).
  std::map<int, std::vector<Eigen::Vector3d>> box_centers, piece_centers, standing_centers;
  std::map<int, std::string> box_heights;  // per view: the box's z range above the table
  for (const auto& lmsg : labels.get())
  {
    const int frame = truth.frameOf(lmsg->header.stamp);
    ASSERT_GE(frame, 0);
    EXPECT_EQ(lmsg->header.frame_id, "base_link");
    tabletop_segmentation::ObjectArray::ConstPtr result;
    for (const auto& m : objects.get())
      if (m->header.stamp == lmsg->header.stamp) result = m;
    ASSERT_TRUE(result) << "labels without objects for frame " << frame;
    const auto segs = segments(*lmsg);
    pcl::PointCloud<pcl::PointXYZ> points;
    std::vector<uint32_t> merged;
    for (const auto& seg : segs)
    {
      const Eigen::Vector3d c = mean(seg.second);
      const int k = nearestObject(truth, c, 1.0);
      if (k < 0) continue;
      const auto& t = truth.objects[static_cast<std::size_t>(k)];
      if ((t.center - c).head<2>().norm() > 0.5 * t.dims.head<2>().norm() + 0.01) continue;
      for (const auto& q : seg.second)
      {
        points.push_back(pcl::PointXYZ(float(q.x()), float(q.y()), float(q.z())));
        merged.push_back(static_cast<uint32_t>(k + 1));
      }
    }
    tabletop::TablePlane plane;
    tabletop::TableHull hull;
    plane.found = result->table.found;
    for (int i = 0; i < 4; ++i) plane.coefficients[i] = float(result->table.coefficients[i]);
    for (const auto& v : result->table.convex_hull.points) hull.vertices.emplace_back(v.x, v.y, v.z);
    const auto& tp = result->table.pose;
    hull.pose = Eigen::Isometry3f::Identity();
    hull.pose.linear() = Eigen::Quaternionf(float(tp.orientation.w), float(tp.orientation.x), float(tp.orientation.y),
                                            float(tp.orientation.z))
                             .normalized()
                             .toRotationMatrix();
    hull.pose.translation() = Eigen::Vector3f(float(tp.position.x), float(tp.position.y), float(tp.position.z));
    const auto boxes =
        tabletop::computeObjects(points, merged, static_cast<uint32_t>(truth.objects.size()), plane, hull);
    for (const auto& b : boxes)
      if (b.point_count > 0)
      {
        box_centers[static_cast<int>(b.label) - 1].push_back(b.box_pose.translation().cast<double>());
        // The same box with its bottom on the table whatever is visible (the object stands there).
        Eigen::Vector3d standing = b.box_pose.translation().cast<double>();
        standing.z() = truth.table_height + 0.5 * (standing.z() + 0.5 * b.box_dimensions.z() - truth.table_height);
        standing_centers[static_cast<int>(b.label) - 1].push_back(standing);
        // The box's bottom and top above the table (0 = it reaches down to the table).
        const double center_z = b.box_pose.translation().z() - truth.table_height;
        box_heights[static_cast<int>(b.label) - 1] +=
            " " + std::to_string(frame) + ":[" + std::to_string(center_z - 0.5 * b.box_dimensions.z()).substr(0, 5) +
            ", " + std::to_string(center_z + 0.5 * b.box_dimensions.z()).substr(0, 5) + "]";
      }
    // The biggest piece's own box, as published.
    std::map<int, std::pair<uint32_t, Eigen::Vector3d>> biggest;
    for (const auto& o : result->objects)
    {
      const Eigen::Vector3d c(o.centroid.x, o.centroid.y, o.centroid.z);
      const int k = nearestObject(truth, c, 1.0);
      if (k < 0) continue;
      const auto& t = truth.objects[static_cast<std::size_t>(k)];
      if ((t.center - c).head<2>().norm() > 0.5 * t.dims.head<2>().norm() + 0.01) continue;
      if (!biggest.count(k) || biggest[k].first < o.point_count)
        biggest[k] = {o.point_count,
                      Eigen::Vector3d(o.box_pose.position.x, o.box_pose.position.y, o.box_pose.position.z)};
    }
    for (const auto& entry : biggest) piece_centers[entry.first].push_back(entry.second.second);
  }
  double worst_box_spread = 0, worst_box_xy = 0, worst_box_truth = 0, worst_standing = 0;
  for (const auto& entry : box_centers)
  {
    const auto& t = truth.objects[static_cast<std::size_t>(entry.first)];
    double spread = 0, spread_xy = 0, to_truth = 0;
    for (const auto& a : entry.second)
    {
      to_truth = std::max(to_truth, (a - t.center).norm());
      for (const auto& b : entry.second)
      {
        spread = std::max(spread, (a - b).norm());
        spread_xy = std::max(spread_xy, (a - b).head<2>().norm());
      }
    }
    double standing_spread = 0;
    for (const auto& a : standing_centers[entry.first])
      for (const auto& b : standing_centers[entry.first]) standing_spread = std::max(standing_spread, (a - b).norm());
    worst_standing = std::max(worst_standing, standing_spread);
    double piece_spread = 0;
    for (const auto& a : piece_centers[entry.first])
      for (const auto& b : piece_centers[entry.first]) piece_spread = std::max(piece_spread, (a - b).norm());
    // Where the object stands on the table (its box center in base_link's x/y, what a grasp
    // planner takes) must not depend on the view: within 1 cm across all views (measured 8.3 mm
    // at worst). In z it may (an object whose lower part one view cannot see: doc/frames.md).
    EXPECT_LT(spread_xy, 0.01) << "object " << t.label << ": its box center in base_link x/y moves between views";
    worst_box_spread = std::max(worst_box_spread, spread);
    worst_box_xy = std::max(worst_box_xy, spread_xy);
    worst_box_truth = std::max(worst_box_truth, to_truth);
    std::cout << "object " << t.label << " (" << t.shape << "): box center in base_link over " << entry.second.size()
              << " views spreads " << spread << " m (" << spread_xy << " m in x/y), at most " << to_truth
              << " m from the true center, " << standing_spread
              << " m with its bottom put on the table; the biggest piece's box center spreads " << piece_spread
              << " m over " << piece_centers[entry.first].size()
              << " views; box z above the table per frame:" << box_heights[entry.first] << "\n";
  }
  std::cout << "per view: worst box-center spread " << worst_box_spread << " m (x/y " << worst_box_xy
            << " m), worst box center to truth " << worst_box_truth << " m, worst spread with the bottom on the table "
            << worst_standing << " m\n";

  // Fusion: the fused cloud of the last 3 views (3 viewpoints) vs each of those views.
  const std::size_t views = truth.frames.size();
  std::vector<std::map<uint32_t, std::vector<Eigen::Vector3d>>> single;
  for (const auto& msg : labels.get())
  {
    const int frame = truth.frameOf(msg->header.stamp);
    if (frame >= static_cast<int>(views) - 3) single.push_back(segments(*msg));
  }
  ASSERT_EQ(single.size(), 3u);
  std::map<uint32_t, std::vector<Eigen::Vector3d>> fused;
  for (const auto& msg : fused_labels.get())
    if (msg->header.stamp == last)
    {
      EXPECT_EQ(msg->header.frame_id, "base_link");
      fused = segments(*msg);
    }
  std::size_t fused_points = 0;
  for (const auto& msg : fused_cloud.get())
    if (msg->header.stamp == last)
    {
      EXPECT_EQ(msg->header.frame_id, "base_link");
      fused_points = msg->width * msg->height;
    }
  EXPECT_GT(fused_points, 10000u);
  const double leaf = 0.005;
  // Coverage of a true object: occupied voxels of every segment whose centroid lies in its footprint
  // (all pieces, should the segmentation split it).
  auto coverage = [&](const std::map<uint32_t, std::vector<Eigen::Vector3d>>& segs, std::size_t object)
  {
    std::vector<Eigen::Vector3d> points;
    for (const auto& s : segs)
    {
      const Eigen::Vector3d c = mean(s.second);
      const auto& t = truth.objects[object];
      if (nearestObject(truth, c, 1.0) == static_cast<int>(object) &&
          (t.center - c).head<2>().norm() <= 0.5 * t.dims.head<2>().norm() + 0.01)
        points.insert(points.end(), s.second.begin(), s.second.end());
    }
    return occupiedVoxels(points, leaf);
  };
  int revealed = 0, compared = 0;
  for (std::size_t i = 0; i < truth.objects.size(); ++i)
  {
    const std::size_t f = coverage(fused, i);
    std::size_t s = 0;
    int seen = 0;
    for (const auto& segs : single)
    {
      const std::size_t c = coverage(segs, i);
      s = std::max(s, c);
      seen += c > 0 ? 1 : 0;
    }
    std::cout << "object " << truth.objects[i].label << ": " << f << " occupied " << leaf * 1000
              << " mm voxels in the fused cloud, at most " << s << " in one view (seen in " << seen << " views)\n";
    if (seen < 2) continue;  // seen from one side only: nothing to reveal
    ++compared;
    if (f > s) ++revealed;
  }
  EXPECT_GE(compared, 2);
  EXPECT_EQ(revealed, compared)
      << "the fused cloud should cover more of every object seen from several sides than any single view";

  // Once every side is fused, an object's centroid no longer depends on the view: the fused results
  // of frames 2..5 (each the last 3 viewpoints) agree within 1 cm.
  std::map<int, std::vector<Eigen::Vector3d>> fused_centroids;
  int fused_results = 0;
  for (const auto& msg : fused_objects.get())
  {
    const int frame = truth.frameOf(msg->header.stamp);
    if (frame < 2) continue;  // fewer than 3 views fused yet
    EXPECT_EQ(msg->header.frame_id, "base_link");
    ++fused_results;
    for (const auto& entry : objectCentroids(*msg)) fused_centroids[entry.first].push_back(entry.second);
  }
  EXPECT_GE(fused_results, 3);
  for (const auto& entry : fused_centroids)
  {
    double spread = 0;
    for (const auto& a : entry.second)
      for (const auto& b : entry.second) spread = std::max(spread, (a - b).norm());
    std::cout << "object " << truth.objects[static_cast<std::size_t>(entry.first)].label << ": fused centroid over "
              << entry.second.size() << " fused results spreads " << spread << " m\n";
    EXPECT_EQ(entry.second.size(), static_cast<std::size_t>(fused_results))
        << "object " << truth.objects[static_cast<std::size_t>(entry.first)].label << " missing from a fused result";
    EXPECT_LT(spread, 0.01) << "object " << truth.objects[static_cast<std::size_t>(entry.first)].label;
  }
  EXPECT_EQ(fused_centroids.size(), truth.objects.size());

  // Services: ~publish republishes the fusion of the last 3 views; after ~reset it is empty.
  std_srvs::Trigger publish;
  const std::size_t before = fused_cloud.size();
  ASSERT_TRUE(ros::service::call("/tabletop/accumulator/publish", publish));
  EXPECT_TRUE(publish.response.success);
  EXPECT_NE(publish.response.message.find("from 3 view(s)"), std::string::npos) << publish.response.message;
  ASSERT_TRUE(waitFor([&] { return fused_cloud.size() > before; }, 20.0));
  EXPECT_EQ(fused_cloud.get().back()->width * fused_cloud.get().back()->height, fused_points);
  std_srvs::Empty reset;
  ASSERT_TRUE(ros::service::call("/tabletop/accumulator/reset", reset));
  ASSERT_TRUE(ros::service::call("/tabletop/accumulator/publish", publish));
  EXPECT_FALSE(publish.response.success);
  ASSERT_TRUE(waitFor([&] { return fused_cloud.size() > before + 1; }, 20.0));
  EXPECT_EQ(fused_cloud.get().back()->width * fused_cloud.get().back()->height, 0u);
  EXPECT_EQ(fused_cloud.get().back()->header.frame_id, "base_link");
}

// Looping bag: after the clock jumps back, frames are processed again (the tf buffer was reset,
// and, through the chain (~sync_stages given), every synchronised stage's synchronizer), and the
// frame in flight at the jump is not lost.
TEST_F(Replay, LoopingBagKeepsWorking)
{
  const Truth truth = loadTruth(bagDir() + "/moving.truth");
  const int per_loop = static_cast<int>(truth.frames.size());
  ASSERT_GE(per_loop, 4);
  std::vector<std::string> sync_stages;
  pnh_.param("sync_stages", sync_stages, sync_stages);
  Collector<tabletop_segmentation::ObjectArray> objects;
  objects.start(nh_, "/tabletop/objects");
  Diagnostics diagnostics;
  diagnostics.start(nh_);
  // Good results in the loop after the `jump`-th jump back (up to the next jump); -1 before that
  // jump. At most the frame that races the jump (its transform arriving before the clock) may be lost.
  auto loopAfterJump = [&](int jump)
  {
    const auto msgs = objects.get();
    std::size_t j = 0;
    for (int k = 0; k < jump; ++k)
    {
      ++j;
      while (j < msgs.size() && !(msgs[j]->header.stamp < msgs[j - 1]->header.stamp)) ++j;
      if (j >= msgs.size()) return -1;
    }
    int good = 0;
    for (std::size_t k = j; k < msgs.size() && (k == j || !(msgs[k]->header.stamp < msgs[k - 1]->header.stamp)); ++k)
      if (msgs[k]->table.found && !msgs[k]->objects.empty() && msgs[k]->header.frame_id == "base_link") ++good;
    return good;
  };
  // The results as loops of frame indices ("|" at a jump back, "!" after a result that is not good).
  auto describe = [&]
  {
    std::ostringstream out;
    const auto msgs = objects.get();
    for (std::size_t k = 0; k < msgs.size(); ++k)
    {
      if (k > 0 && msgs[k]->header.stamp < msgs[k - 1]->header.stamp) out << "| ";
      out << truth.frameOf(msgs[k]->header.stamp);
      if (!(msgs[k]->table.found && !msgs[k]->objects.empty() && msgs[k]->header.frame_id == "base_link")) out << "!";
      out << " ";
    }
    return out.str();
  };
  // Two loops after two jumps: the second jump finds whatever the first loop left in the queues.
  const bool looped = waitFor([&] { return loopAfterJump(1) >= per_loop - 1 && loopAfterJump(3) >= 0; }, 90.0);
  std::cout << "results by loop (frame indices): " << describe() << std::endl;
  ASSERT_TRUE(looped) << "results: " << objects.size()
                      << ", good results in the loop after the first jump: " << loopAfterJump(1) << " of " << per_loop
                      << ", frames: " << describe();
  EXPECT_GE(loopAfterJump(2), per_loop - 1) << "good results in the loop after the second jump, frames: " << describe();
  // The last frame of a loop is still on its way when the clock jumps back: the old time line's
  // transforms (and synchronizer) are kept for it, so at least one of the two loops is complete
  // (before they were, that frame was lost at every jump).
  EXPECT_EQ(std::max(loopAfterJump(1), loopAfterJump(2)), per_loop)
      << "no loop after a jump is complete, frames: " << describe();
  ASSERT_TRUE(waitFor(
      [&] {
        return diagnostics.number({"transformer", ": tf"}, "tf resets (clock jumped back)") >= 1;
      },
      20.0));
  for (const auto& stage : sync_stages)
  {
    const std::vector<std::string> name{"tabletop/" + stage + ": sync"};
    EXPECT_TRUE(waitFor([&] { return diagnostics.number(name, "synchronizer resets (clock jumped back)") >= 2; }, 20.0))
        << stage << ": synchronizer resets " << diagnostics.number(name, "synchronizer resets (clock jumped back)");
  }
  for (const auto& msg : objects.get()) EXPECT_EQ(msg->header.frame_id, "base_link");
}

// A cloud moved into base_link in another process arrives without its viewpoint. With
// ~viewpoint_frame the chain's normal stage and the composite take it from tf2: every normal faces
// the camera and the objects equal the offline pipeline's with the camera as viewpoint. Without it
// (the documented fallback) every normal faces base_link's origin, as the offline pipeline with the
// viewpoint there. A viewpoint frame tf does not know: every frame dropped and counted.
TEST_F(Replay, ViewpointOverTheWire)
{
  const Truth truth = loadTruth(bagDir() + "/moving.truth");
  const std::size_t frames = truth.frames.size();
  ASSERT_GE(frames, 6u);
  struct Pipeline
  {
    std::string ns, normals_topic;
    bool viewpoint;
    Collector<tabletop_segmentation::ObjectArray> objects;
    Collector<sensor_msgs::PointCloud2> normals;
  };
  std::vector<std::unique_ptr<Pipeline>> pipelines;
  for (const auto& p : {std::make_tuple("/vp_chain", "/vp_chain/normals/output", true),
                        std::make_tuple("/vp_composite", "/vp_composite/segmentation/normals/output", true),
                        std::make_tuple("/no_vp", "/no_vp/segmentation/normals/output", false)})
  {
    auto pipeline = std::make_unique<Pipeline>();
    pipeline->ns = std::get<0>(p);
    pipeline->normals_topic = std::get<1>(p);
    pipeline->viewpoint = std::get<2>(p);
    pipeline->objects.start(nh_, pipeline->ns + "/objects");
    pipeline->normals.start(nh_, pipeline->normals_topic);
    pipelines.push_back(std::move(pipeline));
  }
  Collector<tabletop_segmentation::ObjectArray> missing;
  missing.start(nh_, "/vp_missing/objects");
  Diagnostics diagnostics;
  diagnostics.start(nh_);
  const std::vector<std::string> missing_status{"vp_missing/segmentation: viewpoint"};
  // The bag starts paused: play it once every pipeline has this test as a listener (so that, lazy,
  // it subscribed to the other process's clouds) and that process listens to the bag's clouds.
  ASSERT_TRUE(waitFor(
      [&]
      {
        for (const auto& p : pipelines)
          if (p->objects.publishers() == 0 || p->normals.publishers() == 0) return false;
        return missing.publishers() > 0;
      },
      60.0))
      << "the pipelines' outputs did not connect";
  // Every pipeline subscribed (the chain's transformer, in front of it, subscribes last of the chain;
  // the composites themselves), the manager connected to the other process's clouds and that
  // process to the bag's.
  ASSERT_TRUE(waitFor(
      [&]
      {
        for (const char* input : {"vp_chain/transformer: input", "vp_composite/segmentation: input",
                                  "no_vp/segmentation: input", "vp_missing/segmentation: input"})
          if (diagnostics.number({input}, "subscribed") != 1) return false;
        return inboundConnected("/vp_manager", "/wire_transformer/output") &&
               inboundConnected("/wire_transformer", "/camera/depth_registered/points");
      },
      60.0))
      << "the pipelines did not subscribe to the clouds";
  ASSERT_TRUE(ros::service::waitForService("/player/pause_playback", ros::Duration(30.0)));
  std_srvs::SetBool play;
  play.request.data = false;
  ASSERT_TRUE(ros::service::call("/player/pause_playback", play)) << play.response.message;
  ASSERT_TRUE(waitFor(
      [&]
      {
        for (const auto& p : pipelines)
          if (p->objects.size() < frames || p->normals.size() < frames) return false;
        return true;
      },
      180.0))
      << pipelines[0]->objects.size() << " / " << pipelines[1]->objects.size() << " / " << pipelines[2]->objects.size()
      << " results";
  // The stages' diagnostics run on ROS time, which stops with the bag: once it is played, this test
  // moves /clock on so that they report the last frames too.
  ros::Publisher clock = nh_.advertise<rosgraph_msgs::Clock>("/clock", 10);
  double t = truth.frames.back().stamp.toSec() + 10.0;
  waitFor(
      [&]
      {
        rosgraph_msgs::Clock c;
        c.clock = ros::Time(t += 0.1);
        clock.publish(c);
        return diagnostics.number(missing_status, "frames dropped (no viewpoint transform)") >= long(frames);
      },
      30.0);

  const BagContents bag = readBag(bagDir() + "/moving.bag");
  tabletop::PipelineParams params = tabletop::loadParamsYaml(TABLETOP_SOURCE_DIR "/config/tabletop.yaml");
  params.plane.axis_mode = "fixed";
  params.plane.axis_x = 0.0;
  params.plane.axis_y = 0.0;
  params.plane.axis_z = 1.0;
  const tabletop::TabletopPipeline pipeline(params);
  for (const auto& p : pipelines)
  {
    SCOPED_TRACE(p->ns);
    // Normals: each one faces the viewpoint (dot(n, viewpoint - p) >= 0, with a float margin).
    std::size_t normals = 0, away_from_viewpoint = 0, facing_camera = 0;
    for (const auto& msg : p->normals.get())
    {
      EXPECT_EQ(msg->header.frame_id, "base_link");
      const Eigen::Vector3d camera = bag.baseOptical(msg->header.stamp).translation();
      const Eigen::Vector3d viewpoint = p->viewpoint ? camera : Eigen::Vector3d::Zero();
      sensor_msgs::PointCloud2ConstIterator<float> x(*msg, "x"), nx(*msg, "normal_x");
      for (; x != x.end(); ++x, ++nx)
      {
        const Eigen::Vector3d q(x[0], x[1], x[2]), n(nx[0], nx[1], nx[2]);
        if (!q.allFinite() || !n.allFinite()) continue;
        ++normals;
        if (n.dot((viewpoint - q).normalized()) < -1e-3) ++away_from_viewpoint;
        if (n.dot(camera - q) > 0) ++facing_camera;
      }
    }
    EXPECT_GT(normals, 10000u);
    EXPECT_EQ(away_from_viewpoint, 0u) << "normals not facing " << (p->viewpoint ? "the camera" : "base_link's origin");
    // Objects: equal to the offline pipeline's on the bag-transformed cloud with the same viewpoint.
    double worst = 0;
    int inside = 0, outside = 0;
    for (const auto& msg : p->objects.get())
    {
      const int frame = truth.frameOf(msg->header.stamp);
      SCOPED_TRACE("frame " + std::to_string(frame));
      ASSERT_GE(frame, 0);
      EXPECT_EQ(msg->header.frame_id, "base_link");
      ASSERT_TRUE(bag.clouds.count(msg->header.stamp));
      pcl::PointCloud<pcl::PointXYZRGB> camera_cloud, base;
      pcl::fromROSMsg(*bag.clouds.at(msg->header.stamp), camera_cloud);
      const Eigen::Isometry3d base_optical = bag.baseOptical(msg->header.stamp);
      pcl::transformPointCloud(camera_cloud, base, Eigen::Affine3f(base_optical.matrix().cast<float>()), true);
      base.sensor_origin_ = Eigen::Vector4f::Zero();
      if (p->viewpoint) base.sensor_origin_.head<3>() = base_optical.translation().cast<float>();
      tabletop::PipelineResult<pcl::PointXYZRGB> offline;
      pipeline.process(base, offline);
      EXPECT_EQ(msg->status, offline.status);
      ASSERT_EQ(msg->objects.size(), offline.objects.size());
      for (std::size_t i = 0; i < offline.objects.size(); ++i)
      {
        const auto& o = msg->objects[i];
        const Eigen::Vector3d c(o.centroid.x, o.centroid.y, o.centroid.z);
        const double d = (c - offline.objects[i].centroid.cast<double>()).norm();
        worst = std::max(worst, d);
        EXPECT_LT(d, 0.002) << "object " << i;
        const int k = nearestObject(truth, c, 1.0);
        const bool in = k >= 0 && (truth.objects[std::size_t(k)].center - c).head<2>().norm() <=
                                      0.5 * truth.objects[std::size_t(k)].dims.head<2>().norm() + 0.01;
        (in ? inside : outside)++;
      }
    }
    if (p->viewpoint)
    {
      EXPECT_GE(inside, 3 * static_cast<int>(frames));
    }
    std::cout << p->ns << ": " << normals << " normals, " << facing_camera << " facing the camera ("
              << 100.0 * double(facing_camera) / double(std::max<std::size_t>(1, normals)) << " %), "
              << away_from_viewpoint << " not facing the viewpoint; objects inside a true object " << inside
              << ", outside " << outside << "; worst centroid difference to the offline pipeline " << worst << " m\n";
  }
  // Unknown viewpoint frame: every frame dropped (counted), none answered.
  EXPECT_EQ(diagnostics.number(missing_status, "frames dropped (no viewpoint transform)"), long(frames));
  EXPECT_EQ(diagnostics.number(missing_status, "frames given the viewpoint"), 0);
  EXPECT_EQ(missing.size(), 0u);
}

// A synchronised stage (TableHull, ~input + ~plane) fed by this test over the wire, with this test
// driving /clock: frames complete before the jump, then only the ~plane halves of 5 more frames
// (left queued in the synchronizer, as when a stage misses a message), then the clock jumps back
// and whole frames come again. Each frame has its own table height, so a cloud paired with another
// frame's plane shows. The frames after the jump must all be answered, each with its own plane.
// Without the reset neither policy answers the frames after the jump (checked with the reset disabled):
// ExactTime evicts the new, earlier-stamped frames first when its queue is full.
TEST(SyncReset, FramesAfterAClockJumpAreSynchronised)
{
  ros::NodeHandle nh, pnh("~");
  std::string ns;
  pnh.param<std::string>("stage", ns, "/hull");
  ros::Publisher clock = nh.advertise<rosgraph_msgs::Clock>("/clock", 10);
  ros::Publisher cloud_pub = nh.advertise<sensor_msgs::PointCloud2>(ns + "/input", 10);
  ros::Publisher plane_pub = nh.advertise<tabletop_segmentation::Table>(ns + "/plane", 10);
  Collector<tabletop_segmentation::Table> tables;
  tables.start(nh, ns + "/table");
  Diagnostics diagnostics;
  diagnostics.start(nh);
  const std::vector<std::string> status{ns.substr(1) + ": sync"};
  // Nothing here is ordered by sleeping: the stage's "sync" diagnostics (published every wall second,
  // stamped with the stage's ros::Time::now()) say which clock the stage has seen and how many
  // messages reached its synchronizer; each step waits for them.
  long received = 0;  // messages the test sent to the stage
  auto stageSaw = [&](double t)
  {
    return waitFor(
        [&] {
          return diagnostics.stamp(status) == ros::Time(t) &&
                 diagnostics.number(status, "messages received") >= received;
        },
        20.0);
  };
  double clock_now = 0.0;
  auto setClock = [&](double t)  // true once the stage saw it (before the frame comes)
  {
    rosgraph_msgs::Clock c;
    c.clock = ros::Time(t);
    clock.publish(c);
    clock_now = t;
    return stageSaw(t);
  };
  ASSERT_TRUE(waitFor([&] { return cloud_pub.getNumSubscribers() > 0 && plane_pub.getNumSubscribers() > 0; }, 30.0))
      << "the stage did not subscribe";
  ASSERT_TRUE(waitFor([&] { return tables.publishers() > 0 && clock.getNumSubscribers() > 0; }, 30.0))
      << "the stage's ~table did not connect";
  ASSERT_TRUE(setClock(90.0)) << "the stage did not see the clock";
  auto height = [](double t) { return 0.5 + 0.01 * std::fmod(t, 50.0); };  // 10 -> 0.6, 100 -> 0.5, 103 -> 0.53
  auto plane = [&](double t)
  {
    tabletop_segmentation::Table m;
    m.header.stamp = ros::Time(t);
    m.header.frame_id = "base_link";
    m.found = true;
    m.coefficients = {0.0, 0.0, 1.0, -height(t)};
    m.axis_used.z = 1.0;
    m.axis_source = "fixed";
    m.inlier_count = 400;
    plane_pub.publish(m);
    ++received;
  };
  auto cloud = [&](double t)
  {
    pcl::PointCloud<pcl::PointNormal> c;
    for (int i = 0; i < 20; ++i)
      for (int j = 0; j < 20; ++j)
      {
        pcl::PointNormal q;
        q.x = 0.02f * float(i);
        q.y = 0.03f * float(j);
        q.z = float(height(t));
        q.normal_x = q.normal_y = 0.f;
        q.normal_z = 1.f;
        q.curvature = 0.f;
        c.push_back(q);
      }
    sensor_msgs::PointCloud2 m;
    pcl::toROSMsg(c, m);
    m.header.stamp = ros::Time(t);
    m.header.frame_id = "base_link";
    cloud_pub.publish(m);
    ++received;
  };
  auto answered = [&](double t)
  {
    for (const auto& m : tables.get())
      if (m->header.stamp == ros::Time(t)) return m;
    return tabletop_segmentation::Table::ConstPtr();
  };
  // Before the jump: whole frames are answered.
  for (double t : {95.0, 96.0})
  {
    ASSERT_TRUE(setClock(t)) << "the stage did not see the clock at " << t;
    cloud(t);
    ASSERT_TRUE(stageSaw(t)) << "cloud " << t << " did not reach the synchronizer";
    plane(t);
    ASSERT_TRUE(waitFor([&] { return bool(answered(t)); }, 10.0)) << "frame " << t << " before the jump";
  }
  // Halves of frames: only the plane (5 = the queue size: all stay queued).
  for (double t : {100.0, 101.0, 102.0, 103.0, 104.0})
  {
    ASSERT_TRUE(setClock(t)) << "the stage did not see the clock at " << t;
    plane(t);
  }
  ASSERT_TRUE(stageSaw(clock_now)) << "the half frames did not reach the synchronizer";
  // The clock jumps back; whole frames again, the cloud first, its plane a little later.
  const std::vector<double> after{10.0, 11.0, 12.0, 13.0, 14.0};
  for (double t : after)
  {
    ASSERT_TRUE(setClock(t)) << "the stage did not see the clock at " << t;
    cloud(t);
    ASSERT_TRUE(stageSaw(t)) << "cloud " << t << " did not reach the synchronizer";
    plane(t);
  }
  waitFor([&] { return std::all_of(after.begin(), after.end(), [&](double t) { return bool(answered(t)); }); }, 10.0);
  for (double t : after)
  {
    const auto m = answered(t);
    ASSERT_TRUE(m) << "frame " << t << " after the jump was not answered";
    EXPECT_TRUE(m->found);
    EXPECT_NEAR(m->coefficients[3], -height(t), 1e-5) << "frame " << t << " paired with another frame's plane";
    ASSERT_GE(m->convex_hull.points.size(), 3u);
    for (const auto& v : m->convex_hull.points) EXPECT_NEAR(v.z, height(t), 1e-4) << "frame " << t;
  }
  for (const auto& m : tables.get()) EXPECT_LT(m->header.stamp.toSec(), 100.0) << "a half frame was answered";
  EXPECT_TRUE(
      waitFor([&] { return diagnostics.number(status, "synchronizer resets (clock jumped back)") >= 1; }, 10.0));
  EXPECT_EQ(diagnostics.number(status, "synchronizer resets (clock jumped back)"), 1);
}

// Missing transforms: the first frames have no tf; they are dropped and counted, the others processed.
TEST_F(Replay, MissingTfFramesAreDropped)
{
  const Truth truth = loadTruth(bagDir() + "/missing.truth");
  std::set<ros::Time> with_tf, without_tf;
  for (const auto& f : truth.frames) (f.tf ? with_tf : without_tf).insert(f.stamp);
  ASSERT_EQ(without_tf.size(), 2u);
  ASSERT_GE(with_tf.size(), 3u);
  Collector<tabletop_segmentation::ObjectArray> objects;
  objects.start(nh_, "/tabletop/objects");
  Diagnostics diagnostics;
  diagnostics.start(nh_);
  const std::vector<std::string> gate{"transformer", ": tf"};
  ASSERT_TRUE(waitFor([&] { return objects.size() >= with_tf.size(); }, 150.0)) << "results: " << objects.size();
  ASSERT_TRUE(waitFor(
      [&]
      {
        return diagnostics.number(gate, "frames dropped (no transform)") >= 2 &&
               diagnostics.number(gate, "frames transformed") >= static_cast<long>(with_tf.size());
      },
      20.0));
  EXPECT_EQ(diagnostics.number(gate, "frames dropped (no transform)"), 2);
  EXPECT_EQ(diagnostics.number(gate, "frames transformed"), static_cast<long>(with_tf.size()));
  std::set<ros::Time> got;
  for (const auto& msg : objects.get())
  {
    EXPECT_EQ(msg->header.frame_id, "base_link");
    EXPECT_TRUE(msg->table.found);
    EXPECT_FALSE(msg->objects.empty());
    EXPECT_EQ(without_tf.count(msg->header.stamp), 0u) << "a frame without tf was processed";
    got.insert(msg->header.stamp);
  }
  EXPECT_EQ(got, with_tf);
}

}  // namespace

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_frames_replay");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
