// Single generated objects stay one object under the stereo-like and the ToF-like noise models of
// the scene generator (the refinement must not cut an object at its own noise), and the PCL
// tutorial's stereo mug scene gives one object, the mug (skips when ../shared is absent).
#include <gtest/gtest.h>
#include <tabletop_segmentation/pipeline.h>

#include <filesystem>

#include "generated_scene.h"
#include "scene/scene_generator.h"
#include "tools/cloud_io.h"
#include "tools/metrics.h"

namespace
{

namespace ts = tabletop::scene;

using tabletop_test::colorCloud;

/// Share of generated one-object scenes (seeds 1..n) in which the object comes out as exactly one
/// object matching it (IoU >= 0.5) and nothing else is found.
double wholeShare(ts::NoiseModel model, uint32_t n, std::string& failures)
{
  tabletop::TabletopPipeline pipe;
  uint32_t whole = 0, counted = 0;
  for (uint32_t seed = 1; seed <= n; ++seed)
  {
    ts::WorldSpec ws;
    ws.seed = seed;
    ws.min_objects = ws.max_objects = 1;
    const ts::World world = ts::generateWorld(ws);
    ts::RenderSpec rs;
    rs.seed = seed;
    rs.noise_model = model;
    const ts::Scene s = ts::render(world, ts::defaultCamera(world, seed), rs);
    if (s.visible_points.empty() || s.visible_points[0] < 300)  // out of view: nothing to keep whole
      continue;
    ++counted;
    std::vector<uint32_t> gt;
    const auto cloud = colorCloud(s.cloud, gt);
    tabletop::PipelineResult<pcl::PointXYZRGB> r;
    pipe.process(cloud, r);
    const tabletop::SceneScore sc = tabletop::scoreScene(gt, r.labels);
    if (r.objects.size() == 1 && sc.matches == 1)
      ++whole;
    else
      failures += " " + std::to_string(seed) + "(" + std::to_string(r.objects.size()) + " objects)";
  }
  return counted ? static_cast<double>(whole) / counted : 0.0;
}

TEST(SensorNoise, SingleObjectsStayWholeUnderStereoNoise)
{
  std::string failures;
  const double share = wholeShare(ts::NoiseModel::stereo, 60, failures);
  std::printf("stereo: %.3f whole;%s\n", share, failures.c_str());
  EXPECT_GE(share, 0.98) << "split or lost:" << failures;
}

TEST(SensorNoise, SingleObjectsStayWholeUnderTofNoise)
{
  std::string failures;
  const double share = wholeShare(ts::NoiseModel::tof, 60, failures);
  std::printf("tof: %.3f whole;%s\n", share, failures.c_str());
  EXPECT_GE(share, 0.98) << "split or lost:" << failures;
}

TEST(SensorNoise, NoiseModelsByName)
{
  for (ts::NoiseModel m : {ts::NoiseModel::kinect, ts::NoiseModel::stereo, ts::NoiseModel::tof})
    EXPECT_EQ(ts::noiseModelFromName(ts::noiseModelName(m)), m);
  EXPECT_THROW(ts::noiseModelFromName("lidar"), std::invalid_argument);
}

TEST(SensorNoise, PclStereoMugIsOneObject)
{
  const std::string path = std::string(TABLETOP_SOURCE_DIR) + "/../shared/data/pcl/table_scene_mug_stereo_textured.pcd";
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) GTEST_SKIP() << path << " not found";
  const tabletop::LoadedCloud in = tabletop::loadCloud(path);
  ASSERT_TRUE(in.xyzrgb) << "expected an xyzrgb cloud";
  tabletop::TabletopPipeline pipe;
  tabletop::PipelineResult<pcl::PointXYZRGB> r;
  pipe.process(*in.xyzrgb, r);
  ASSERT_TRUE(r.plane.found) << r.status;
  ASSERT_EQ(r.objects.size(), 1u) << r.status;
  // The mug: about 10 cm tall and 8-13 cm across (with its handle), standing on the table.
  const tabletop::ObjectInfo& mug = r.objects[0];
  std::printf("mug: %zu points, box %.3f x %.3f x %.3f m\n", mug.point_count, mug.box_dimensions.x(),
              mug.box_dimensions.y(), mug.box_dimensions.z());
  EXPECT_GT(mug.point_count, 12000u);
  EXPECT_NEAR(mug.box_dimensions.z(), 0.10, 0.025);
  EXPECT_LT(std::max(mug.box_dimensions.x(), mug.box_dimensions.y()), 0.16);
}

}  // namespace
