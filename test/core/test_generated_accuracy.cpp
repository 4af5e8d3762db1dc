// Accuracy of the default pipeline on generated scenes (always runs: no external data).
// The scenes come from the project's own generator (random tables, tilts, boxes and cylinders,
// some touching, some stacked, some cut by the image border, Kinect-like noise, NaN holes).
#include <gtest/gtest.h>
#include <tabletop_segmentation/pipeline.h>

#include <cmath>

#include "generated_scene.h"
#include "scene/scene_generator.h"
#include "tools/metrics.h"

namespace
{

using tabletop_test::colorCloud;

}  // namespace

TEST(GeneratedScenes, DefaultConfigSegmentsTwentyScenes)
{
  tabletop::TabletopPipeline pipe;
  tabletop::Totals totals;
  double worst_normal_deg = 0;
  for (uint32_t seed = 1; seed <= 20; ++seed)
  {
    const tabletop::scene::Scene s = tabletop::scene::generateScene(seed);
    std::vector<uint32_t> gt;
    const auto cloud = colorCloud(s.cloud, gt);
    tabletop::PipelineResult<pcl::PointXYZRGB> r;
    pipe.process(cloud, r);
    ASSERT_TRUE(r.plane.found) << "seed " << seed << ": " << r.status;
    const Eigen::Vector3f truth = s.table_plane_camera.head<3>().normalized();
    const double deg = std::acos(std::min(1.f, r.plane.coefficients.head<3>().dot(truth))) * 180.0 / M_PI;
    worst_normal_deg = std::max(worst_normal_deg, deg);
    ASSERT_EQ(r.labels.size(), cloud.size());
    totals.add(tabletop::scoreScene(gt, r.labels));
  }
  std::printf("generated scenes: %s; worst table normal error %.2f deg\n", tabletop::formatCounts(totals).c_str(),
              worst_normal_deg);
  EXPECT_LT(worst_normal_deg, 1.0);
  // Measured: F1 0.92 over seeds 1-30 (touching objects with flush faces are the misses).
  EXPECT_GE(totals.f1(), 0.88);
  EXPECT_GE(totals.precision(), 0.93);
  EXPECT_LT(totals.tablePercent(), 1.0);
}
