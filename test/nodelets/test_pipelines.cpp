// rostest client: the shipped step lists (config/pipelines/) run in the chain (tabletop_pipeline_loader),
// the composite (~pipeline) and the core (what the CLI runs) with the same objects; a reconfigure
// of a step of a custom chain takes effect on the next frame.
//   ~cases: list of {file: LIST.yaml, input: TOPIC, prefixes: [NS, ...], surfaces: N (optional: surfaces
//   the result must have)}
#include <gtest/gtest.h>
#include <pcl/common/io.h>
#include <pcl_conversions/pcl_conversions.h>
#include <tabletop_segmentation/pipeline.h>
#include <tabletop_segmentation/steps.h>

#include <random>

#include "ros_wait.h"
#include "scene/shelves.h"
#include "test_scene.h"

namespace
{
using namespace tabletop_test::ros_wait;

struct Case
{
  std::string file, input;
  std::vector<std::string> prefixes;
  int surfaces = -1;
};

std::vector<Case> cases()
{
  XmlRpc::XmlRpcValue v;
  std::vector<Case> out;
  if (!ros::NodeHandle("~").getParam("cases", v) || v.getType() != XmlRpc::XmlRpcValue::TypeArray) return out;
  for (int i = 0; i < v.size(); ++i)
  {
    Case c;
    c.file = static_cast<std::string>(v[i]["file"]);
    c.input = static_cast<std::string>(v[i]["input"]);
    for (int k = 0; k < v[i]["prefixes"].size(); ++k)
      c.prefixes.push_back(static_cast<std::string>(v[i]["prefixes"][k]));
    if (v[i].hasMember("surfaces")) c.surfaces = static_cast<int>(v[i]["surfaces"]);
    out.push_back(c);
  }
  return out;
}

/// Boxes floating in free space (no table), 0.3 m apart, 1 m in front of the camera.
sensor_msgs::PointCloud2 floatingScene()
{
  pcl::PointCloud<pcl::PointXYZRGB> cloud;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-0.04f, 0.04f);
  for (int k = 0; k < 3; ++k)
    for (int i = 0; i < 3000; ++i)
    {
      pcl::PointXYZRGB p;
      p.x = (k - 1) * 0.3f + u(rng);
      p.y = u(rng);
      p.z = 1.0f + u(rng);
      p.r = static_cast<uint8_t>(60 * k + 40);
      p.g = 120;
      p.b = 200;
      cloud.push_back(p);
    }
  sensor_msgs::PointCloud2 msg;
  pcl::toROSMsg(cloud, msg);
  msg.header.frame_id = "camera_rgb_optical_frame";
  return msg;
}

/// A generated scene with three surfaces (the table, a side table, a shelf board), objects on each.
sensor_msgs::PointCloud2 shelvesScene()
{
  tabletop::scene::ShelfSpec spec;
  spec.seed = 1;
  spec.surfaces = 3;
  const tabletop::scene::ShelfScene s = tabletop::scene::generateShelfScene(spec);
  pcl::PointCloud<pcl::PointXYZRGB> cloud;
  pcl::copyPointCloud(s.scene.cloud, cloud);
  sensor_msgs::PointCloud2 msg;
  pcl::toROSMsg(cloud, msg);
  msg.header.frame_id = "camera_rgb_optical_frame";
  return msg;
}

const sensor_msgs::PointCloud2& sceneFor(const Case& c)
{
  static const sensor_msgs::PointCloud2 table = tabletop_test::render(tabletop_test::defaultScene());
  static const sensor_msgs::PointCloud2 floating = floatingScene();
  static const sensor_msgs::PointCloud2 shelves = shelvesScene();
  if (c.input.find("shelves") != std::string::npos) return shelves;
  return c.input.find("free") != std::string::npos ? floating : table;
}

/// What the CLI (the core) finds with the list on the same cloud.
std::vector<tabletop::ObjectInfo> coreObjects(const Case& c, const sensor_msgs::PointCloud2& msg, std::string* status,
                                              std::size_t* surfaces)
{
  pcl::PointCloud<pcl::PointXYZRGB> cloud;
  pcl::fromROSMsg(msg, cloud);
  tabletop::PipelineResult<pcl::PointXYZRGB> r;
  tabletop::TabletopPipeline(tabletop::StepList::fromFile(c.file)).process(cloud, r);
  *status = r.status;
  *surfaces = r.plane.found ? 1 + r.more_planes.size() : 0;
  return r.objects;
}

}  // namespace

TEST(Pipelines, SameObjectsInCoreCompositeAndChain)
{
  ros::NodeHandle nh;
  const std::vector<Case> all = cases();
  ASSERT_EQ(all.size(), 4u);
  for (const Case& c : all)
  {
    SCOPED_TRACE(c.file);
    const sensor_msgs::PointCloud2& scene = sceneFor(c);
    std::string status;
    std::size_t surfaces = 0;
    const std::vector<tabletop::ObjectInfo> expected = coreObjects(c, scene, &status, &surfaces);
    ASSERT_GE(expected.size(), 1u) << status;
    if (c.surfaces >= 0) ASSERT_EQ(surfaces, static_cast<std::size_t>(c.surfaces)) << "the core's surfaces";
    ScenePublisher pub(nh, c.input);
    std::vector<std::unique_ptr<Collector<ObjectArray>>> objects;
    for (const auto& p : c.prefixes) objects.emplace_back(new Collector<ObjectArray>(nh, p + "/objects"));
    ASSERT_TRUE(pub.waitSubscribers(c.prefixes.size(), 60.0));
    warmUp(pub, objects, scene);
    if (HasFatalFailure()) return;
    pub.publish(scene, kStamp);
    for (std::size_t k = 0; k < c.prefixes.size(); ++k)
    {
      SCOPED_TRACE(c.prefixes[k]);
      const auto a = objects[k]->waitFor(kStamp);
      ASSERT_TRUE(a) << "no result for the frame";
      EXPECT_EQ(a->header.stamp, kStamp);
      EXPECT_EQ(a->status, status);
      ASSERT_EQ(a->objects.size(), expected.size()) << a->status;
      // Every surface published, the table first (as the existing table field).
      ASSERT_EQ(a->surfaces.size(), surfaces);
      if (surfaces > 0) EXPECT_EQ(a->surfaces[0].coefficients, a->table.coefficients);
      for (const auto& t : a->surfaces) EXPECT_GE(t.convex_hull.points.size(), 3u);
      for (std::size_t i = 0; i < expected.size(); ++i)
      {
        EXPECT_EQ(a->objects[i].surface, expected[i].surface) << "object " << i;
        EXPECT_EQ(a->objects[i].point_count, expected[i].point_count) << "object " << i;
        EXPECT_NEAR(a->objects[i].centroid.x, expected[i].centroid.x(), 1e-4) << "object " << i;
        EXPECT_NEAR(a->objects[i].centroid.y, expected[i].centroid.y(), 1e-4) << "object " << i;
        EXPECT_NEAR(a->objects[i].centroid.z, expected[i].centroid.z(), 1e-4) << "object " << i;
      }
    }
  }
}

TEST(Pipelines, ReconfigureOfAStepOfACustomChainTakesEffectOnTheNextFrame)
{
  ros::NodeHandle nh;
  std::string node;
  ros::NodeHandle("~").param<std::string>("reconfigure_node", node, "/chain_free/clusters");
  Case c;
  c.input = "/free/points";
  const sensor_msgs::PointCloud2& scene = sceneFor(c);
  ScenePublisher pub(nh, c.input);
  const std::string prefix = node.substr(0, node.rfind('/'));
  std::vector<std::unique_ptr<Collector<ObjectArray>>> objects;
  objects.emplace_back(new Collector<ObjectArray>(nh, prefix + "/objects"));
  ASSERT_TRUE(pub.waitSubscribers(1, 60.0));
  warmUp(pub, objects, scene);
  if (HasFatalFailure()) return;
  dynamic_reconfigure::Config applied;
  // A tolerance wider than the gaps joins the three boxes into one object.
  ASSERT_TRUE(reconfigure(node, "tolerance", 0.5, &applied));
  EXPECT_DOUBLE_EQ(configValue(applied, "tolerance"), 0.5);
  const ros::Time joined(1797133300, 1);
  pub.publish(scene, joined);
  auto a = objects[0]->waitFor(joined);
  ASSERT_TRUE(a);
  EXPECT_EQ(a->objects.size(), 1u);
  ASSERT_TRUE(reconfigure(node, "tolerance", 0.02, &applied));
  const ros::Time apart(1797133300, 2);
  pub.publish(scene, apart);
  a = objects[0]->waitFor(apart);
  ASSERT_TRUE(a);
  EXPECT_EQ(a->objects.size(), 3u);
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_pipelines");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
