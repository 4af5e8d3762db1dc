// Box / cylinder fitting on the project's generated scenes (boxes and upright cylinders of
// 4-25 cm, Kinect-like noise): the object the camera sees whole gets the solid it is, with
// its dimensions within 1 cm.
#include <gtest/gtest.h>
#include <tabletop_segmentation/pipeline.h>
#include <tabletop_segmentation/primitives.h>

#include <algorithm>
#include <cmath>

#include "generated_scene.h"
#include "scene/scene_generator.h"

namespace
{

tabletop::scene::Scene makeScene(uint32_t seed)
{
  tabletop::scene::WorldSpec spec;
  spec.seed = seed;
  const tabletop::scene::World world = tabletop::scene::generateWorld(spec);
  tabletop::scene::RenderSpec render;
  render.seed = seed;
  render.nan_holes = false;  // a hole across an object's outline would cut the shape being tested
  return tabletop::scene::render(world, tabletop::scene::defaultCamera(world, seed), render);
}

}  // namespace

TEST(Primitives, BoxesAndCylindersOfGeneratedScenes)
{
  tabletop::TabletopPipeline pipe;
  int checked = 0, right_type = 0, right_size = 0, boxes = 0, cylinders = 0;
  double worst_cm = 0.0;
  for (uint32_t seed = 1; seed <= 16; ++seed)
  {
    const tabletop::scene::Scene s = makeScene(seed);
    std::vector<uint32_t> gt;
    const auto cloud = tabletop_test::colorCloud(s.cloud, gt);
    tabletop::PipelineResult<pcl::PointXYZRGB> r;
    pipe.process(cloud, r);
    ASSERT_TRUE(r.plane.found) << "seed " << seed;
    const auto prims = tabletop::fitPrimitives(cloud, r.objects);
    ASSERT_EQ(prims.size(), r.objects.size());
    for (std::size_t k = 0; k < r.objects.size(); ++k)
    {
      const uint32_t label = tabletop_test::matchTruth(r.objects[k], gt, 0.9);
      if (label == 0) continue;
      const std::size_t t = (label - tabletop::scene::kFirstObjectLabel) / tabletop::scene::kLabelStep;
      if (!tabletop_test::seenWhole(s, t)) continue;
      const tabletop::scene::Object& truth = s.world.objects[t];
      const tabletop::Primitive& p = prims[k];
      ++checked;
      const bool is_box = truth.shape == "box";
      (is_box ? boxes : cylinders)++;
      const bool type_ok = p.type == (is_box ? tabletop::Primitive::Type::Box : tabletop::Primitive::Type::Cylinder);
      right_type += type_ok;
      // Footprint sizes compared sorted (a box's x and y may come out swapped), height as is.
      float a[2] = {p.dimensions.x(), p.dimensions.y()}, b[2] = {truth.dimensions.x(), truth.dimensions.y()};
      std::sort(a, a + 2);
      std::sort(b, b + 2);
      const double err =
          std::max({std::abs(a[0] - b[0]), std::abs(a[1] - b[1]), std::abs(p.dimensions.z() - truth.dimensions.z())});
      if (type_ok)
      {
        worst_cm = std::max(worst_cm, 100.0 * err);
        right_size += err <= 0.01;
      }
      if (!type_ok || err > 0.01)
        std::printf("seed %u object %u (%s %.3f %.3f %.3f): fitted %s %.3f %.3f %.3f, residuals box %.4f cyl %.4f\n",
                    seed, label, truth.shape.c_str(), truth.dimensions.x(), truth.dimensions.y(), truth.dimensions.z(),
                    p.typeName(), p.dimensions.x(), p.dimensions.y(), p.dimensions.z(), p.box_residual,
                    p.cylinder_residual);
      // The pose stands on the table normal, and the residual reported is the chosen solid's.
      EXPECT_GT(p.pose.rotation().col(2).dot(r.plane.coefficients.head<3>()), 0.999f);
      EXPECT_FLOAT_EQ(p.residual, std::min(p.box_residual, p.cylinder_residual));
    }
  }
  std::printf(
      "%d objects seen whole (%d boxes, %d cylinders): %d of the right type, %d of them within 1 cm "
      "(worst %.2f cm)\n",
      checked, boxes, cylinders, right_type, right_size, worst_cm);
  ASSERT_GE(checked, 30);
  ASSERT_GE(boxes, 10);
  ASSERT_GE(cylinders, 5);
  EXPECT_GE(right_type, 0.95 * checked);
  EXPECT_GE(right_size, 0.95 * checked);
}

TEST(Primitives, TableIsAThinBoxUnderThePlane)
{
  tabletop::TableHull hull;
  hull.vertices = {{-0.5f, -0.3f, 0.f}, {0.5f, -0.3f, 0.f}, {0.5f, 0.3f, 0.f}, {-0.5f, 0.3f, 0.f}};
  hull.size = Eigen::Vector2f(1.0f, 0.6f);
  hull.pose = Eigen::Translation3f(0.f, 0.f, 0.75f) * Eigen::Isometry3f::Identity();
  tabletop::PrimitiveParams params;
  params.table_thickness = 0.04f;
  const tabletop::Primitive t = tabletop::tablePrimitive(hull, params);
  EXPECT_EQ(t.type, tabletop::Primitive::Type::Box);
  EXPECT_NEAR(t.dimensions.x(), 1.0f, 1e-6f);
  EXPECT_NEAR(t.dimensions.y(), 0.6f, 1e-6f);
  EXPECT_NEAR(t.dimensions.z(), 0.04f, 1e-6f);
  EXPECT_NEAR(t.pose.translation().z() + 0.5f * t.dimensions.z(), 0.75f, 1e-6f);  // top face on the plane
  EXPECT_EQ(tabletop::tablePrimitive(tabletop::TableHull()).type, tabletop::Primitive::Type::None);
}

TEST(Primitives, DegenerateObjectsGiveNone)
{
  pcl::PointCloud<pcl::PointXYZ> cloud;
  cloud.push_back(pcl::PointXYZ(0.f, 0.f, 1.f));
  cloud.push_back(pcl::PointXYZ(std::nanf(""), 0.f, 1.f));
  std::vector<tabletop::ObjectInfo> objects(3);
  objects[1].indices = {0, 1};
  objects[2].indices = {0, 1, 7};  // an index past the cloud is skipped, not read
  const auto prims = tabletop::fitPrimitives(cloud, objects);
  ASSERT_EQ(prims.size(), 3u);
  for (const auto& p : prims) EXPECT_EQ(p.type, tabletop::Primitive::Type::None);
}
