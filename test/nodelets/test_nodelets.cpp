// rostest client for the nodelet suite. One binary; each .test file selects its cases with
// --gtest_filter and configures them through private parameters:
//   ~prefixes   list of output namespaces to check ("/chain", "/composite", ...)
//   ~input      the topic the scene is published on (default /scene/points)
// Every wait is on a message (condition variable with a timeout); nothing sleeps and polls.
#include <diagnostic_msgs/DiagnosticArray.h>
#include <dynamic_reconfigure/Config.h>
#include <dynamic_reconfigure/Reconfigure.h>
#include <geometry_msgs/PointStamped.h>
#include <geometry_msgs/PolygonStamped.h>
#include <geometry_msgs/PoseArray.h>
#include <gtest/gtest.h>
#include <nodelet/NodeletList.h>
#include <nodelet/NodeletLoad.h>
#include <nodelet/NodeletUnload.h>
#include <pcl_msgs/ModelCoefficients.h>
#include <pcl_msgs/PointIndices.h>
#include <ros/master.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Log.h>
#include <sensor_msgs/PointCloud2.h>
#include <sys/wait.h>
#include <tabletop_segmentation/CloudAddress.h>
#include <tabletop_segmentation/ObjectArray.h>
#include <unistd.h>
#include <visualization_msgs/MarkerArray.h>

#include <algorithm>
#include <condition_variable>
#include <csignal>
#include <fstream>
#include <iomanip>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "ros_wait.h"
#include "test_scene.h"

namespace
{
using tabletop_segmentation::ObjectArray;

using namespace tabletop_test::ros_wait;

struct Truth
{
  tabletop_test::Scene scene = tabletop_test::defaultScene();
  sensor_msgs::PointCloud2 cloud = tabletop_test::render(scene);
};

Truth& truth()
{
  static Truth t;
  return t;
}

Eigen::Vector3f toEigen(const geometry_msgs::Point& p)
{
  return Eigen::Vector3f(p.x, p.y, p.z);
}

/// Checks an ObjectArray of the default scene against the ground truth (boxes: `expected` indices).
void checkObjects(const ObjectArray& a, const std::vector<int>& expected, const std::string& what)
{
  SCOPED_TRACE(what);
  const tabletop_test::Scene& s = truth().scene;
  EXPECT_EQ(a.header.stamp, kStamp) << "stamp must survive to the nanosecond";
  EXPECT_EQ(a.header.frame_id, "camera_rgb_optical_frame");
  ASSERT_TRUE(a.table.found) << a.status;
  const Eigen::Vector3f n(a.table.coefficients[0], a.table.coefficients[1], a.table.coefficients[2]);
  const double angle = std::acos(std::min(1.0f, n.normalized().dot(s.normalInCamera()))) * 180.0 / M_PI;
  EXPECT_LT(angle, 1.0) << "table normal off by " << angle << " deg";
  EXPECT_GE(a.table.convex_hull.points.size(), 3u);
  EXPECT_GT(a.table.inlier_count, 1000u);
  ASSERT_EQ(a.objects.size(), expected.size()) << "status: " << a.status;
  for (int bi : expected)
  {
    const tabletop_test::Box& box = s.boxes[bi];
    const Eigen::Vector3f center = s.table_in_camera * box.center;
    const tabletop_segmentation::Object* best = nullptr;
    float best_d = 1e9f;
    for (const auto& o : a.objects)
    {
      const Eigen::Vector3f c(o.box_pose.position.x, o.box_pose.position.y, o.box_pose.position.z);
      if ((c - center).norm() < best_d)
      {
        best_d = (c - center).norm();
        best = &o;
      }
    }
    ASSERT_NE(best, nullptr);
    SCOPED_TRACE("box " + std::to_string(bi));
    EXPECT_LT(best_d, 0.02f) << "box center off";
    const float fx = std::max<float>(best->box_dimensions.x, best->box_dimensions.y);
    const float fy = std::min<float>(best->box_dimensions.x, best->box_dimensions.y);
    EXPECT_NEAR(fx, std::max(box.size.x(), box.size.y()), 0.015);
    EXPECT_NEAR(fy, std::min(box.size.x(), box.size.y()), 0.015);
    EXPECT_NEAR(best->box_dimensions.z, box.size.z(), 0.015);
    EXPECT_NEAR(best->aabb_min.z, box.bottom(), 0.02);
    EXPECT_NEAR(best->aabb_max.z, box.top(), 0.015);
    ASSERT_TRUE(best->has_color) << "color must survive to the objects";
    EXPECT_NEAR(best->color.r * 255.f, box.r, 25.f);
    EXPECT_NEAR(best->color.g * 255.f, box.g, 25.f);
    EXPECT_NEAR(best->color.b * 255.f, box.b, 25.f);
    EXPECT_EQ(best->point_count, best->indices.size());
    EXPECT_GT(best->point_count, 300u);
    EXPECT_EQ(best->centroid_stamped.header.stamp, kStamp);
    for (int i : best->indices) ASSERT_TRUE(i >= 0 && i < 640 * 480) << i;
  }
}

/// Per-object point counts from a labels cloud (uint32 "label" field).
std::map<uint32_t, uint32_t> labelCounts(const sensor_msgs::PointCloud2& c)
{
  std::map<uint32_t, uint32_t> counts;
  int offset = -1;
  for (const auto& f : c.fields)
    if (f.name == "label") offset = int(f.offset);
  if (offset < 0) return counts;
  for (std::size_t i = 0; i < std::size_t(c.width) * c.height; ++i)
  {
    uint32_t l;
    std::memcpy(&l, &c.data[i * c.point_step + offset], 4);
    if (l) ++counts[l];
  }
  return counts;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// The full chain and the composite on the test scene: content, stamps on every output, equality.
TEST(Scene, ChainAndComposite)
{
  ros::NodeHandle nh;
  const std::vector<std::string> ps = prefixes();
  ASSERT_FALSE(ps.empty());
  ScenePublisher pub(nh, inputTopic());
  std::vector<std::unique_ptr<Collector<ObjectArray>>> objects;
  std::vector<std::unique_ptr<Collector<sensor_msgs::PointCloud2>>> labels, biggest;
  std::vector<std::unique_ptr<Collector<geometry_msgs::PoseArray>>> centroids;
  std::vector<std::unique_ptr<Collector<geometry_msgs::PointStamped>>> biggest_centroid;
  std::vector<std::unique_ptr<Collector<visualization_msgs::MarkerArray>>> markers;
  for (const auto& p : ps)
  {
    objects.emplace_back(new Collector<ObjectArray>(nh, p + "/objects"));
    labels.emplace_back(new Collector<sensor_msgs::PointCloud2>(nh, p + "/labels"));
    biggest.emplace_back(new Collector<sensor_msgs::PointCloud2>(nh, p + "/biggest"));
    centroids.emplace_back(new Collector<geometry_msgs::PoseArray>(nh, p + "/centroids"));
    biggest_centroid.emplace_back(new Collector<geometry_msgs::PointStamped>(nh, p + "/biggest_centroid"));
    markers.emplace_back(new Collector<visualization_msgs::MarkerArray>(nh, p + "/markers"));
  }
  // Intermediates, by their names in the chain (<prefix>/<stage>/...) and in the composite
  // (<prefix>/segmentation/<stage>/...): both are checked for the exact stamp.
  std::vector<std::unique_ptr<Collector<sensor_msgs::PointCloud2>>> clouds;
  std::vector<std::unique_ptr<Collector<pcl_msgs::PointIndices>>> indices;
  std::vector<std::unique_ptr<Collector<pcl_msgs::ModelCoefficients>>> models;
  std::vector<std::unique_ptr<Collector<geometry_msgs::PolygonStamped>>> polygons;
  std::vector<std::unique_ptr<Collector<tabletop_segmentation::Table>>> tables;
  for (const auto& p : ps)
  {
    const std::string base = p == "/composite" ? p + "/segmentation" : p;
    for (const char* t :
         {"/voxel_grid/output", "/crop/output", "/normals/output", "/plane/output", "/hull/output", "/prism/output"})
      clouds.emplace_back(new Collector<sensor_msgs::PointCloud2>(nh, base + t));
    indices.emplace_back(new Collector<pcl_msgs::PointIndices>(nh, base + "/plane/inliers"));
    indices.emplace_back(new Collector<pcl_msgs::PointIndices>(nh, base + "/prism/indices"));
    models.emplace_back(new Collector<pcl_msgs::ModelCoefficients>(nh, base + "/plane/model"));
    polygons.emplace_back(new Collector<geometry_msgs::PolygonStamped>(nh, base + "/hull/polygon"));
    tables.emplace_back(new Collector<tabletop_segmentation::Table>(nh, base + "/plane/table"));
    tables.emplace_back(new Collector<tabletop_segmentation::Table>(nh, base + "/hull/table"));
  }
  ASSERT_TRUE(pub.waitSubscribers(1, 30.0));
  warmUp(pub, truth().cloud, objects, labels, biggest, centroids, biggest_centroid, markers, clouds, indices, models,
         polygons, tables);
  if (HasFatalFailure()) return;

  pub.publish(truth().cloud, kStamp);
  std::vector<boost::shared_ptr<const ObjectArray>> results;
  for (std::size_t k = 0; k < ps.size(); ++k)
  {
    SCOPED_TRACE(ps[k]);
    auto a = objects[k]->waitFor(kStamp);
    ASSERT_TRUE(a) << ps[k] << "/objects: no result for the frame";
    checkObjects(*a, {0, 1, 2}, ps[k]);
    results.push_back(a);

    auto l = labels[k]->waitFor(kStamp);
    ASSERT_TRUE(l) << "no labels";
    EXPECT_EQ(l->width, 640u);
    EXPECT_EQ(l->height, 480u);
    const auto counts = labelCounts(*l);
    ASSERT_EQ(counts.size(), a->objects.size());
    for (const auto& o : a->objects)
    {
      ASSERT_TRUE(counts.count(o.label));
      EXPECT_EQ(counts.at(o.label), o.point_count) << "label " << o.label;
    }
    auto b = biggest[k]->waitFor(kStamp);
    ASSERT_TRUE(b);
    uint32_t most = 0;
    for (const auto& o : a->objects) most = std::max(most, o.point_count);
    EXPECT_EQ(std::size_t(b->width) * b->height, most);
    auto c = centroids[k]->waitFor(kStamp);
    ASSERT_TRUE(c);
    EXPECT_EQ(c->poses.size(), a->objects.size());
    auto bc = biggest_centroid[k]->waitFor(kStamp);
    ASSERT_TRUE(bc);
    EXPECT_TRUE(std::isfinite(bc->point.x));
    auto m = markers[k]->waitFor(kStamp);
    ASSERT_TRUE(m);
    for (const auto& mk : m->markers) EXPECT_EQ(mk.header.stamp, kStamp);
    EXPECT_GE(m->markers.size(), 1 + 2 * a->objects.size());
    EXPECT_EQ(objects[k]->count(kStamp), 1) << "one result per input frame";
  }
  for (auto& c : clouds)
    EXPECT_TRUE(c->waitFor(kStamp, 10.0)) << c->topic() << ": no message with the exact input stamp";
  for (auto& c : indices) EXPECT_TRUE(c->waitFor(kStamp, 10.0)) << c->topic();
  for (auto& c : models) EXPECT_TRUE(c->waitFor(kStamp, 10.0)) << c->topic();
  for (auto& c : polygons) EXPECT_TRUE(c->waitFor(kStamp, 10.0)) << c->topic();
  for (auto& c : tables) EXPECT_TRUE(c->waitFor(kStamp, 10.0)) << c->topic();

  // Every pipeline gives the same result for the same input.
  for (std::size_t k = 1; k < results.size(); ++k)
  {
    SCOPED_TRACE(ps[0] + " vs " + ps[k]);
    const ObjectArray &x = *results[0], &y = *results[k];
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(x.table.coefficients[i], y.table.coefficients[i], 1e-5);
    EXPECT_EQ(x.table.inlier_count, y.table.inlier_count);
    ASSERT_EQ(x.objects.size(), y.objects.size());
    for (std::size_t i = 0; i < x.objects.size(); ++i)
    {
      const auto &a = x.objects[i], &b = y.objects[i];
      EXPECT_EQ(a.label, b.label);
      EXPECT_LT((toEigen(a.centroid) - toEigen(b.centroid)).norm(), 1e-4);
      EXPECT_NEAR(a.box_dimensions.x, b.box_dimensions.x, 1e-4);
      EXPECT_NEAR(a.box_dimensions.y, b.box_dimensions.y, 1e-4);
      EXPECT_NEAR(a.box_dimensions.z, b.box_dimensions.z, 1e-4);
      EXPECT_EQ(a.point_count, b.point_count);
      EXPECT_EQ(a.indices, b.indices);
    }
  }

  // A chain of the fixed-stage nodelets (~fixed_stage_chains): in one manager its clusters stage maps
  // its labels through the voxel grid's index (the same labels as the composite, checked above),
  // never by the grid lookup; a chain whose voxels come over the wire (~grid_labelled, e.g. split over
  // two managers) by the grid lookup only. (A step chain's labels travel with the frame.)
  std::vector<std::string> grid_labelled, fixed_stage_chains;
  ros::param::get("~grid_labelled", grid_labelled);
  ros::param::get("~fixed_stage_chains", fixed_stage_chains);
  for (const auto& p : fixed_stage_chains)
  {
    const bool by_wire = std::count(grid_labelled.begin(), grid_labelled.end(), p) > 0;
    const std::string name = p.substr(1) + "/clusters: labels";  // diagnostic names have no leading '/'
    std::mutex mutex;
    std::condition_variable cv;
    std::map<std::string, std::string> values;
    ros::Subscriber sub =
        nh.subscribe<diagnostic_msgs::DiagnosticArray>("/diagnostics", 50,
                                                       [&](const diagnostic_msgs::DiagnosticArray::ConstPtr& msg)
                                                       {
                                                         std::lock_guard<std::mutex> lock(mutex);
                                                         for (const auto& status : msg->status)
                                                           if (status.name == name)
                                                             for (const auto& kv : status.values)
                                                               values[kv.key] = kv.value;
                                                         cv.notify_all();
                                                       });
    std::unique_lock<std::mutex> lock(mutex);
    const std::string by_index = "frames labelled through the voxel index (one voxel grid run, in this manager)";
    const std::string by_grid = "frames labelled by a grid lookup (voxels from elsewhere, or over the wire)";
    ASSERT_TRUE(
        cv.wait_for(lock, std::chrono::seconds(10), [&] { return values.count(by_index) && values.count(by_grid); }))
        << "no diagnostics '" << name << "' within 10 s";
    EXPECT_GE(std::stoull(values[by_wire ? by_grid : by_index]), 1u) << name;
    EXPECT_EQ(values[by_wire ? by_index : by_grid], "0") << name;
  }
}

// ---------------------------------------------------------------------------------------------
// Runtime reconfiguration: the prism's height_max below the held (tallest) box drops it; an
// invalid value is refused and the previous one stays; restoring brings the box back.
TEST(Reconfigure, PrismHeightMax)
{
  ros::NodeHandle nh;
  const std::vector<std::string> ps = prefixes();
  std::vector<std::string> prism_nodes;
  ros::NodeHandle("~").getParam("prism_nodes", prism_nodes);
  ASSERT_EQ(ps.size(), prism_nodes.size());
  ScenePublisher pub(nh, inputTopic());
  std::vector<std::unique_ptr<Collector<ObjectArray>>> objects;
  for (const auto& p : ps) objects.emplace_back(new Collector<ObjectArray>(nh, p + "/objects"));
  ASSERT_TRUE(pub.waitSubscribers(1, 30.0));
  warmUp(pub, objects, truth().cloud);
  if (HasFatalFailure()) return;

  auto frame = [&](int sec, const std::vector<int>& expected, const std::string& what)
  {
    const ros::Time stamp(sec, 408474291);
    pub.publish(truth().cloud, stamp);
    for (std::size_t k = 0; k < ps.size(); ++k)
    {
      auto a = objects[k]->waitFor(stamp);
      ASSERT_TRUE(a) << ps[k] << ": no result";
      ObjectArray copy = *a;
      EXPECT_EQ(copy.header.stamp, stamp);
      copy.header.stamp = kStamp;  // checkObjects compares with kStamp
      for (auto& o : copy.objects) o.centroid_stamped.header.stamp = kStamp;
      checkObjects(copy, expected, ps[k] + " " + what);
    }
  };
  frame(2000, {0, 1, 2}, "defaults");
  dynamic_reconfigure::Config applied;
  for (const auto& node : prism_nodes)
  {
    ASSERT_TRUE(reconfigure(node, "height_max", 0.2, &applied)) << node;
    EXPECT_DOUBLE_EQ(configValue(applied, "height_max"), 0.2);
  }
  frame(2001, {0, 1}, "height_max 0.2 (held box above it)");
  for (const auto& node : prism_nodes)
  {
    // height_min above height_max: refused, the previous configuration stays in force.
    ASSERT_TRUE(reconfigure(node, "height_min", 0.5, &applied)) << node;
    EXPECT_DOUBLE_EQ(configValue(applied, "height_min"), 0.01) << "an invalid value must be refused";
    EXPECT_DOUBLE_EQ(configValue(applied, "height_max"), 0.2);
    double on_server = 0;
    ASSERT_TRUE(ros::param::get(node + "/height_min", on_server));
    EXPECT_DOUBLE_EQ(on_server, 0.01) << "the server's config must be reset to the valid one";

    // Outside its range ([-1, 10] m): refused as sent, not clamped to -1 and adopted.
    ASSERT_TRUE(reconfigure(node, "height_min", -5.0, &applied)) << node;
    EXPECT_DOUBLE_EQ(configValue(applied, "height_min"), 0.01) << node << ": a value outside the range must be refused";
    ASSERT_TRUE(ros::param::get(node + "/height_min", on_server));
    EXPECT_DOUBLE_EQ(on_server, 0.01) << node << ": the server's config must keep the valid one";
  }
  frame(2002, {0, 1}, "after the refused change");
  for (const auto& node : prism_nodes) ASSERT_TRUE(reconfigure(node, "height_max", 0.6, &applied)) << node;
  frame(2003, {0, 1, 2}, "restored");
}

// ---------------------------------------------------------------------------------------------
// Zero copy inside one manager: each stage receives the very cloud object its producer published.
TEST(ZeroCopy, SameObjectAcrossStages)
{
  ros::NodeHandle nh;
  std::string p;
  ros::NodeHandle("~").param<std::string>("prefix", p, "/chain");
  ScenePublisher pub(nh, inputTopic());
  std::vector<std::unique_ptr<Collector<ObjectArray>>> objects;
  objects.emplace_back(new Collector<ObjectArray>(nh, p + "/objects"));
  std::map<std::string, std::unique_ptr<Collector<tabletop_segmentation::CloudAddress>>> addr;
  for (const char* s : {"voxel_grid", "crop", "normals", "plane", "hull", "prism", "clusters"})
    addr[s].reset(new Collector<tabletop_segmentation::CloudAddress>(nh, p + "/" + s + "/debug/addresses"));
  ASSERT_TRUE(pub.waitSubscribers(1, 30.0));
  // Warm up until every address topic has delivered a frame too: the test's subscriptions to the
  // seven debug topics connect asynchronously, and the measured frame is published only once.
  std::vector<Seen*> watched{objects[0].get()};
  for (auto& entry : addr) watched.push_back(entry.second.get());
  warmUpAll(pub, watched, truth().cloud);
  if (HasFatalFailure()) return;
  pub.publish(truth().cloud, kStamp);
  ASSERT_TRUE(objects[0]->waitFor(kStamp));

  // Each stage publishes the address of the cloud it received (direction "input") and of the one it
  // published ("output"). Inside one manager they must be the same object; a stage that got its
  // input over the wire sees a freshly deserialized message (address 0 until converted).
  std::vector<std::string> remote;  // consumers in another process than their producer
  ros::NodeHandle("~").getParam("remote_consumers", remote);
  auto address = [&](const std::string& stage, const std::string& direction)
  {
    return addr[stage]->waitMatch([&](const tabletop_segmentation::CloudAddress& a)
                                  { return a.header.stamp == kStamp && a.direction == direction; },
                                  10.0);
  };
  const std::pair<const char*, const char*> links[] = {{"voxel_grid", "crop"}, {"crop", "normals"},
                                                       {"normals", "plane"},   {"normals", "prism"},
                                                       {"plane", "hull"},      {"prism", "clusters"}};
  for (const auto& link : links)
  {
    SCOPED_TRACE(std::string(link.first) + " -> " + link.second);
    auto out = address(link.first, "output");
    auto in = address(link.second, "input");
    ASSERT_TRUE(out) << "no output address";
    ASSERT_TRUE(in) << "no input address";
    EXPECT_NE(out->cloud_address, 0u);
    EXPECT_FALSE(out->serialized);
    if (std::find(remote.begin(), remote.end(), link.second) == remote.end())
    {
      EXPECT_EQ(in->cloud_address, out->cloud_address) << "the consumer got a copy, not the producer's cloud";
      EXPECT_FALSE(in->serialized);
    }
    else
      EXPECT_TRUE(in->serialized) << "crossing processes, the cloud must arrive serialized";
  }
}

// ---------------------------------------------------------------------------------------------
// Bad input: each frame gets an empty result with its own header from every pipeline (and every
// chain stage), a warning is logged once per kind (throttled), and the next good frame is fine.
namespace
{
sensor_msgs::PointCloud2 emptyCloud()
{
  sensor_msgs::PointCloud2 c = truth().cloud;
  c.width = c.height = 0;
  c.row_step = 0;
  c.data.clear();
  return c;
}
sensor_msgs::PointCloud2 allNaN()
{
  sensor_msgs::PointCloud2 c = truth().cloud;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t i = 0; i < std::size_t(c.width) * c.height; ++i)
    for (int k = 0; k < 3; ++k) std::memcpy(&c.data[i * c.point_step + 4 * k], &nan, 4);
  return c;
}
sensor_msgs::PointCloud2 noXYZ()
{
  sensor_msgs::PointCloud2 c = truth().cloud;
  for (auto& f : c.fields)
    if (f.name == "x" || f.name == "y" || f.name == "z") f.name = "q" + f.name;
  return c;
}
sensor_msgs::PointCloud2 shortData()
{
  sensor_msgs::PointCloud2 c = truth().cloud;
  c.data.resize(c.data.size() / 2);
  return c;
}
sensor_msgs::PointCloud2 smallPointStep()
{
  sensor_msgs::PointCloud2 c = truth().cloud;
  c.point_step = 8;  // the fields need 20 bytes (x y z at 0, 4, 8, rgb at 16)
  c.row_step = c.width * c.point_step;
  c.data.resize(std::size_t(c.row_step) * c.height);
  return c;
}
sensor_msgs::PointCloud2 noTable()
{
  tabletop_test::Scene s = truth().scene;
  s.table_half_x = s.table_half_y = 0.f;  // only the boxes, no table
  return tabletop_test::render(s);
}

struct Warnings
{
  explicit Warnings(ros::NodeHandle& nh) { sub = nh.subscribe("/rosout", 1000, &Warnings::callback, this); }
  void callback(const rosgraph_msgs::LogConstPtr& m)
  {
    std::lock_guard<std::mutex> lock(mutex);
    if (m->level == rosgraph_msgs::Log::WARN) logs.push_back(*m);
  }
  int count(const std::string& node, const std::string& text)
  {
    std::lock_guard<std::mutex> lock(mutex);
    return int(std::count_if(logs.begin(), logs.end(),
                             [&](const rosgraph_msgs::Log& l)
                             { return l.name == node && l.msg.find(text) != std::string::npos; }));
  }
  ros::Subscriber sub;
  std::mutex mutex;
  std::vector<rosgraph_msgs::Log> logs;
};
}  // namespace

TEST(BadInput, EmptyResultsAndRecovery)
{
  ros::NodeHandle nh;
  const std::vector<std::string> ps = prefixes();
  ASSERT_FALSE(ps.empty());
  Warnings warnings(nh);
  ScenePublisher pub(nh, inputTopic());
  std::vector<std::unique_ptr<Collector<ObjectArray>>> objects;
  std::vector<std::unique_ptr<Collector<sensor_msgs::PointCloud2>>> clouds;
  std::vector<std::unique_ptr<Collector<tabletop_segmentation::Table>>> tables;
  for (const auto& p : ps)
  {
    objects.emplace_back(new Collector<ObjectArray>(nh, p + "/objects"));
    const std::string base = p == "/composite" ? p + "/segmentation" : p;
    for (const char* t : {"/voxel_grid/output", "/crop/output", "/normals/output", "/plane/output", "/prism/output"})
      clouds.emplace_back(new Collector<sensor_msgs::PointCloud2>(nh, base + t));
    tables.emplace_back(new Collector<tabletop_segmentation::Table>(nh, base + "/hull/table"));
  }
  ASSERT_TRUE(pub.waitSubscribers(1, 30.0));
  warmUp(pub, truth().cloud, objects, clouds, tables);
  if (HasFatalFailure()) return;

  const std::vector<std::pair<std::string, sensor_msgs::PointCloud2>> cases = {
      {"empty cloud", emptyCloud()},
      {"all-NaN cloud", allNaN()},
      {"no x/y/z fields", noXYZ()},
      {"data shorter than row_step * height", shortData()},
      {"point_step smaller than the fields", smallPointStep()},
      {"no table", noTable()},
      {"data shorter (again)", shortData()}};
  int sec = 3000;
  for (const auto& c : cases)
  {
    SCOPED_TRACE(c.first);
    const ros::Time stamp(++sec, 408474291);
    pub.publish(c.second, stamp);
    std::vector<std::string> statuses;
    for (std::size_t k = 0; k < ps.size(); ++k)
    {
      auto a = objects[k]->waitFor(stamp);
      ASSERT_TRUE(a) << ps[k] << ": no result for a bad frame";
      EXPECT_EQ(a->header.frame_id, "camera_rgb_optical_frame");
      EXPECT_TRUE(a->objects.empty());
      EXPECT_FALSE(a->table.found);
      EXPECT_NE(a->status.rfind("ok", 0), 0u) << "status must say why: " << a->status;
      statuses.push_back(a->status);
    }
    // The chain and the composite say the same (README lists the values).
    for (std::size_t k = 1; k < statuses.size(); ++k) EXPECT_EQ(statuses[k], statuses[0]) << ps[k] << " vs " << ps[0];
    const std::map<std::string, std::string> expected = {{"empty cloud", "empty input"},
                                                         {"all-NaN cloud", "no valid points"},
                                                         {"no x/y/z fields", "invalid input"},
                                                         {"data shorter than row_step * height", "invalid input"},
                                                         {"point_step smaller than the fields", "invalid input"},
                                                         {"data shorter (again)", "invalid input"}};
    if (expected.count(c.first))
      for (std::size_t k = 0; k < statuses.size(); ++k) EXPECT_EQ(statuses[k], expected.at(c.first)) << ps[k];
    if (c.first == "no table")
      for (std::size_t k = 0; k < statuses.size(); ++k)
        EXPECT_EQ(statuses[k].rfind("no table: ", 0), 0u) << ps[k] << ": " << statuses[k];
    // Every stage answers the frame; with no table only the stages from the plane on are empty.
    const bool has_points = c.first == "no table";
    for (auto& cl : clouds)
    {
      auto m = cl->waitFor(stamp, 10.0);
      ASSERT_TRUE(m) << cl->topic() << ": no (empty) result";
      const bool early =
          cl->topic().find("/plane/") == std::string::npos && cl->topic().find("/prism/") == std::string::npos;
      if (has_points && early)
        EXPECT_GT(std::size_t(m->width) * m->height, 0u) << cl->topic();
      else
        EXPECT_EQ(std::size_t(m->width) * m->height, 0u) << cl->topic();
    }
    for (auto& t : tables)
    {
      auto m = t->waitFor(stamp, 10.0);
      ASSERT_TRUE(m) << t->topic();
      EXPECT_FALSE(m->found);
    }
  }
  // The next good frame is processed normally.
  pub.publish(truth().cloud, kStamp);
  for (std::size_t k = 0; k < ps.size(); ++k)
  {
    auto a = objects[k]->waitFor(kStamp);
    ASSERT_TRUE(a) << ps[k] << ": no result after the bad frames";
    checkObjects(*a, {0, 1, 2}, ps[k] + " after bad input");
  }
  // rosout is asynchronous to the outputs: one more frame through every pipeline before counting.
  const ros::Time extra(3999, 1);
  pub.publish(truth().cloud, extra);
  for (auto& o : objects) EXPECT_TRUE(o->waitFor(extra));
  // The malformed frame was sent twice: one warning per nodelet manager (throttled), naming the reason.
  for (const auto& p : ps)
  {
    const std::string manager = p + "/manager";
    EXPECT_EQ(warnings.count(manager, "row_step * height needs"), 1) << manager;
    EXPECT_EQ(warnings.count(manager, "no 'x' field"), 1) << manager;
    EXPECT_EQ(warnings.count(manager, "point_step 8 is smaller than the fields"), 1) << manager;
  }
}

// ---------------------------------------------------------------------------------------------
// Lazy: nothing upstream is subscribed until ~objects has a listener, and again after it left.
namespace
{
/// Subscribers registered at the master for a topic.
std::vector<std::string> subscribersOf(const std::string& topic)
{
  XmlRpc::XmlRpcValue req, res, payload;
  req[0] = ros::this_node::getName();
  std::vector<std::string> out;
  if (!ros::master::execute("getSystemState", req, res, payload, true)) return out;
  XmlRpc::XmlRpcValue& subs = payload[1];
  for (int i = 0; i < subs.size(); ++i)
    if (std::string(subs[i][0]) == topic)
      for (int j = 0; j < subs[i][1].size(); ++j) out.push_back(std::string(subs[i][1][j]));
  return out;
}
}  // namespace

TEST(Lazy, SubscribesOnlyWhileListened)
{
  ros::NodeHandle nh;
  ScenePublisher pub(nh, inputTopic());
  // Every stage is up once its dynamic_reconfigure server has published (latched): wait for that.
  std::vector<std::unique_ptr<Collector<dynamic_reconfigure::Config>>> ready;
  for (const char* s : {"voxel_grid", "crop", "normals", "plane", "hull", "prism", "clusters"})
    ready.emplace_back(
        new Collector<dynamic_reconfigure::Config>(nh, std::string("/chain/") + s + "/parameter_updates"));
  for (auto& r : ready)
    ASSERT_TRUE(r->waitMatch([](const dynamic_reconfigure::Config&) { return true; }, 30.0)) << r->topic();

  EXPECT_FALSE(pub.waitChange(2.0)) << "the chain subscribed to its input without a listener";
  EXPECT_EQ(pub.subscribers(), 0u);
  // The chain's links are the steps' ~frame topics.
  for (const char* t : {"/chain/voxel_grid/frame", "/chain/normals/frame", "/chain/plane/frame", "/chain/hull/frame",
                        "/chain/prism/frame"})
    EXPECT_TRUE(subscribersOf(t).empty()) << t << " is subscribed";

  {
    std::vector<std::unique_ptr<Collector<ObjectArray>>> objects;
    objects.emplace_back(new Collector<ObjectArray>(nh, "/chain/objects"));
    ASSERT_TRUE(pub.waitSubscribers(1, 30.0)) << "a listener on ~objects must subscribe the chain to its input";
    warmUp(pub, objects, truth().cloud);
    if (HasFatalFailure()) return;
    EXPECT_FALSE(subscribersOf("/chain/prism/frame").empty());
    objects.front()->shutdown();
  }
  EXPECT_TRUE(pub.waitSubscribers(0, 30.0, true)) << "without listeners the chain must unsubscribe from its input";
}

// ---------------------------------------------------------------------------------------------
// Unloading nodelets while data flows, a nodelet with an invalid parameter, and stopping the launch.
namespace
{
/// A roslaunch child process with its output in a file.
class Launch
{
public:
  Launch(const std::vector<std::string>& args, const std::string& log) : log_(log)
  {
    pid_ = fork();
    if (pid_ == 0)
    {
      setpgid(0, 0);
      // Both in append mode: with stdout at its own offset ("w"), later stdout lines overwrote the
      // stderr lines (the errors and warnings) appended in between.
      if (!freopen(log.c_str(), "w", stdout) || !freopen(log.c_str(), "a", stdout) ||
          !freopen(log.c_str(), "a", stderr))
        _exit(127);
      std::vector<char*> argv;
      for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      execvp(argv[0], argv.data());
      _exit(127);
    }
    waiter_ = std::thread(
        [this]
        {
          int status = 0;
          waitpid(pid_, &status, 0);
          std::lock_guard<std::mutex> lock(mutex_);
          status_ = status;
          exited_ = true;
          cv_.notify_all();
        });
  }
  ~Launch()
  {
    // A test that failed before its own interrupt(): roslaunch starts each node in a session of its
    // own (setsid), so a kill of roslaunch's group would leave the manager running. SIGINT first
    // lets roslaunch stop its nodes (it escalates to SIGTERM and SIGKILL itself); SIGKILL only when
    // roslaunch does not exit.
    if (!waitExit(0.0))
    {
      interrupt();
      if (!waitExit(40.0))
      {
        kill(-pid_, SIGKILL);
        waitExit(10.0);
      }
    }
    if (waiter_.joinable()) waiter_.join();
  }
  void interrupt() { kill(pid_, SIGINT); }
  bool waitExit(double timeout)
  {
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_for(lock, std::chrono::duration<double>(timeout), [&] { return exited_; });
  }
  int status() const { return status_; }
  std::string output() const
  {
    std::ifstream f(log_);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
  }

private:
  std::string log_;
  pid_t pid_ = -1;
  std::thread waiter_;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool exited_ = false;
  int status_ = -1;
};
}  // namespace

TEST(Unload, WhileDataFlowsAndCleanStop)
{
  ros::NodeHandle nh;
  const std::string log = "/tmp/tabletop_unload_test_" + std::to_string(getpid()) + ".log";
  {
    Launch launch(
        {"roslaunch", "tabletop_segmentation", "tabletop.launch", "ns:=child", "input:=/scene/points", "lazy:=false"},
        log);
    ScenePublisher pub(nh, inputTopic());
    std::vector<std::unique_ptr<Collector<ObjectArray>>> objects;
    objects.emplace_back(new Collector<ObjectArray>(nh, "/child/objects"));
    ASSERT_TRUE(pub.waitSubscribers(1, 60.0)) << launch.output();
    warmUp(pub, objects, truth().cloud);
    if (HasFatalFailure()) return;

    // Frames keep flowing (20 Hz) while the stages are unloaded one by one, middle stages while the
    // entry stages still feed them, the entry stage last.
    int sec = 5000;
    ros::WallTimer feeder = nh.createWallTimer(
        ros::WallDuration(0.05), [&](const ros::WallTimerEvent&) { pub.publish(truth().cloud, ros::Time(++sec, 0)); });
    const ros::Time before(sec + 3, 0);
    ASSERT_TRUE(objects.front()->waitFor(before, 30.0)) << "frames do not flow";
    for (const char* s : {"clusters", "normals", "hull", "prism", "plane", "crop", "voxel_grid"})
    {
      nodelet::NodeletUnload srv;
      srv.request.name = std::string("/child/") + s;
      ASSERT_TRUE(ros::service::call("/child/manager/unload_nodelet", srv)) << s;
      EXPECT_TRUE(srv.response.success) << s;
    }
    feeder.stop();
    nodelet::NodeletList list;
    ASSERT_TRUE(ros::service::call("/child/manager/list", list)) << "the manager must survive the unloads";
    EXPECT_TRUE(list.response.nodelets.empty());

    // A nodelet with an invalid parameter is refused whole (clear error, nothing half-initialised).
    ros::param::set("/child/bad_voxel_grid/leaf_x", -1.0);
    nodelet::NodeletLoad load;
    load.request.name = "/child/bad_voxel_grid";
    load.request.type = "tabletop_segmentation/VoxelGrid";
    const bool called = ros::service::call("/child/manager/load_nodelet", load);
    EXPECT_FALSE(called && load.response.success) << "a nodelet with leaf_x = -1 must not load";
    ASSERT_TRUE(ros::service::call("/child/manager/list", list)) << "the manager must survive the refused load";
    EXPECT_TRUE(list.response.nodelets.empty());

    // A misspelt key in a stage's namespace is refused at start-up too (it would be ignored).
    ros::param::set("/child/bad_clusters/tolerence", 0.01);
    nodelet::NodeletLoad typo;
    typo.request.name = "/child/bad_clusters";
    typo.request.type = "tabletop_segmentation/EuclideanClusters";
    const bool typo_called = ros::service::call("/child/manager/load_nodelet", typo);
    EXPECT_FALSE(typo_called && typo.response.success) << "a nodelet with a parameter 'tolerence' must not load";
    ASSERT_TRUE(ros::service::call("/child/manager/list", list)) << "the manager must survive the refused load";
    EXPECT_TRUE(list.response.nodelets.empty());

    // A misspelt key right in the composite's namespace too (not a stage's: target_frame).
    ros::param::set("/child/bad_composite/target_frme", std::string("base_link"));
    nodelet::NodeletLoad composite;
    composite.request.name = "/child/bad_composite";
    composite.request.type = "tabletop_segmentation/TabletopSegmentation";
    const bool composite_called = ros::service::call("/child/manager/load_nodelet", composite);
    EXPECT_FALSE(composite_called && composite.response.success) << "a composite with 'target_frme' must not load";
    ASSERT_TRUE(ros::service::call("/child/manager/list", list)) << "the manager must survive the refused load";
    EXPECT_TRUE(list.response.nodelets.empty());

    launch.interrupt();
    ASSERT_TRUE(launch.waitExit(60.0)) << "roslaunch did not stop";
    const std::string out = launch.output();
    EXPECT_TRUE(WIFEXITED(launch.status()) && WEXITSTATUS(launch.status()) == 0) << out;
    EXPECT_EQ(out.find("has died"), std::string::npos) << out;
    EXPECT_EQ(out.find("terminate called"), std::string::npos) << out;
    EXPECT_EQ(out.find("Segmentation fault"), std::string::npos) << out;
    EXPECT_NE(out.find("leaf_x"), std::string::npos) << "the refusal must name the parameter:\n" << out;
    EXPECT_NE(out.find("/child/bad_clusters/tolerence is not a parameter"), std::string::npos)
        << "the refusal must name the misspelt key:\n"
        << out;
    EXPECT_NE(out.find("tolerance, min_cluster_size"), std::string::npos) << "and list the known keys:\n" << out;
    EXPECT_NE(out.find("/child/bad_composite/target_frme is not a parameter here"), std::string::npos)
        << "the composite's refusal must name the misspelt key:\n"
        << out;
  }
  std::remove(log.c_str());
}

// ---------------------------------------------------------------------------------------------
// CloudFileSource: a PCD file -> the pipeline; a missing file is refused at start-up.
namespace
{
/// Writes the cloud's x y z rgb as an ASCII PCD (organized, NaN kept; rgb as packed UINT32).
void writeAsciiPcd(const sensor_msgs::PointCloud2& c, const std::string& path)
{
  std::ofstream f(path);
  f << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\n"
    << "WIDTH " << c.width << "\nHEIGHT " << c.height << "\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS "
    << std::size_t(c.width) * c.height << "\nDATA ascii\n";
  f.precision(9);
  for (std::size_t i = 0; i < std::size_t(c.width) * c.height; ++i)
  {
    float v[3];
    uint32_t rgb;
    std::memcpy(v, &c.data[i * c.point_step], 12);
    std::memcpy(&rgb, &c.data[i * c.point_step + 16], 4);
    for (int k = 0; k < 3; ++k)
    {
      if (std::isnan(v[k]))
        f << "nan";
      else
        f << v[k];
      f << ' ';
    }
    f << rgb << '\n';
  }
}
}  // namespace

TEST(FileSource, FileToPipeline)
{
  ros::NodeHandle nh;
  const std::string path = "/tmp/tabletop_file_source_" + std::to_string(getpid()) + ".pcd";
  writeAsciiPcd(truth().cloud, path);
  Collector<ObjectArray> objects(nh, "/fs/objects");
  ros::param::set("/fs/cloud_file_source/file", path);
  ros::param::set("/fs/cloud_file_source/rate", 2.0);
  ASSERT_TRUE(ros::service::waitForService("/fs/manager/load_nodelet", ros::Duration(30.0)));
  nodelet::NodeletLoad load;
  load.request.name = "/fs/cloud_file_source";
  load.request.type = "tabletop_segmentation/CloudFileSource";
  ASSERT_TRUE(ros::service::call("/fs/manager/load_nodelet", load));
  ASSERT_TRUE(load.response.success);

  auto a = objects.waitMatch([](const ObjectArray& m) { return !m.objects.empty(); }, 60.0);
  ASSERT_TRUE(a) << "no objects from the file";
  ObjectArray copy = *a;
  EXPECT_GT(copy.header.stamp.toSec(), 0.0);
  copy.header.stamp = kStamp;
  for (auto& o : copy.objects) o.centroid_stamped.header.stamp = kStamp;
  checkObjects(copy, {0, 1, 2}, "from the PCD file");

  ros::param::set("/fs/missing_source/file", "/nonexistent/scene.pcd");
  nodelet::NodeletLoad bad;
  bad.request.name = "/fs/missing_source";
  bad.request.type = "tabletop_segmentation/CloudFileSource";
  const bool called = ros::service::call("/fs/manager/load_nodelet", bad);
  EXPECT_FALSE(called && bad.response.success) << "a missing file must be refused";
  nodelet::NodeletList list;
  ASSERT_TRUE(ros::service::call("/fs/manager/list", list)) << "the manager must survive";
  EXPECT_EQ(std::count(list.response.nodelets.begin(), list.response.nodelets.end(), "/fs/missing_source"), 0);
  std::remove(path.c_str());
}

// Under use_sim_time with no /clock (a bag not started, paused or ended) ROS time stands still;
// every stage must still report its diagnostics (they run on a wall timer).
TEST(SimTime, DiagnosticsWithoutClock)
{
  ros::NodeHandle nh;
  ASSERT_TRUE(ros::Time::isSimTime()) << "the .test file must set /use_sim_time";
  std::vector<std::string> expected;
  ros::param::get("~expected", expected);
  ASSERT_FALSE(expected.empty());
  std::mutex mutex;
  std::condition_variable cv;
  std::set<std::string> seen, memory;
  // The "memory" task: the manager's resident set (more than the libraries' few MB) and its heap in use.
  auto memory_reported = [](const diagnostic_msgs::DiagnosticStatus& status)
  {
    long resident = -1, in_use = -1;
    for (const auto& kv : status.values)
    {
      if (kv.key == "resident kB") resident = std::atol(kv.value.c_str());
      if (kv.key == "heap in use kB") in_use = std::atol(kv.value.c_str());
    }
    return resident > 10 * 1024 && in_use > 0;
  };
  ros::Subscriber sub = nh.subscribe<diagnostic_msgs::DiagnosticArray>(
      "/diagnostics", 50,
      [&](const diagnostic_msgs::DiagnosticArray::ConstPtr& msg)
      {
        std::lock_guard<std::mutex> lock(mutex);
        for (const auto& status : msg->status)
          for (const auto& name : expected)
            if (status.name.find(name) != std::string::npos)
            {
              seen.insert(name);
              if (status.name.find(name + " memory") != std::string::npos && memory_reported(status))
                memory.insert(name);
            }
        cv.notify_all();
      });
  std::unique_lock<std::mutex> lock(mutex);
  const bool all = cv.wait_for(lock, std::chrono::seconds(20),
                               [&] { return seen.size() == expected.size() && memory.size() == expected.size(); });
  EXPECT_EQ(ros::Time::now(), ros::Time(0)) << "nothing may publish /clock in this test";
  std::string missing, no_memory;
  for (const auto& name : expected)
  {
    if (!seen.count(name)) missing += " " + name;
    if (!memory.count(name)) no_memory += " " + name;
  }
  EXPECT_TRUE(all) << "no diagnostics within 20 s of wall time from:" << missing
                   << "; no memory task with the resident set and the heap in use from:" << no_memory;
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_nodelets");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  const int rc = RUN_ALL_TESTS();
  spinner.stop();
  ros::shutdown();
  return rc;
}
