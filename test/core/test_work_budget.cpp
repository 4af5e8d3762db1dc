// The clusters stage's work budget: hostile parameter sets (each value inside its range) end a
// frame early with an empty result that says why, and default parameters never reach the budget.
#include <gtest/gtest.h>
#include <pcl/common/io.h>
#include <sys/resource.h>
#include <tabletop_segmentation/pipeline.h>
#include <tabletop_segmentation/work_budget.h>

#include <algorithm>
#include <string>

#include "scene/scene_generator.h"

namespace
{

tabletop::PipelineParams tinyLeaf()
{
  tabletop::PipelineParams p;
  p.voxel_grid.leaf_x = p.voxel_grid.leaf_y = p.voxel_grid.leaf_z = 0.001;
  return p;
}

/// Peak resident memory of this process, MB.
double peakRssMb()
{
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;
}

class WorkBudgetTest : public ::testing::Test
{
protected:
  static void SetUpTestSuite() { pcl::copyPointCloud(tabletop::scene::generateScene(1).cloud, scene_); }
  static tabletop::PipelineResult<pcl::PointXYZRGB> run(const tabletop::PipelineParams& params)
  {
    tabletop::PipelineResult<pcl::PointXYZRGB> out;
    tabletop::TabletopPipeline(params).process(scene_, out);
    return out;
  }
  static void expectEmptyOverBudget(const tabletop::PipelineResult<pcl::PointXYZRGB>& r, const std::string& what)
  {
    EXPECT_EQ(r.status.rfind("over budget: clusters: " + what, 0), 0u) << r.status;
    EXPECT_EQ(r.status.find('\n'), std::string::npos);
    EXPECT_TRUE(r.plane.found);  // the stages before clusters ran
    EXPECT_TRUE(r.clusters.empty());
    EXPECT_TRUE(r.objects.empty());
    ASSERT_EQ(r.labels.size(), scene_.size());
    EXPECT_EQ(std::count(r.labels.begin(), r.labels.end(), 0u), static_cast<long>(r.labels.size()));
  }
  static pcl::PointCloud<pcl::PointXYZRGB> scene_;
};
pcl::PointCloud<pcl::PointXYZRGB> WorkBudgetTest::scene_;

TEST(WorkBudget, ChargesUpToTheLimitThenThrows)
{
  tabletop::WorkBudget b("clusters", 100);
  b.charge(60, "a");
  b.charge(40, "b");
  EXPECT_EQ(b.used(), 100u);
  try
  {
    b.charge(1, "pairs");
    FAIL() << "no OverBudget";
  }
  catch (const tabletop::OverBudget& e)
  {
    EXPECT_STREQ(e.what(), "over budget: clusters: pairs (more than 100)");
  }
  tabletop::WorkBudget huge("clusters", 10);
  EXPECT_THROW(huge.charge(UINT64_MAX, "x"), tabletop::OverBudget);  // no wrap-around
}

TEST_F(WorkBudgetTest, DefaultParametersStayWithinBudget)
{
  const auto r = run(tabletop::PipelineParams());
  EXPECT_EQ(r.status, "ok");
  EXPECT_GE(r.objects.size(), 2u);
  // A 1 mm grid with the default tolerance: more work per point, still inside the budget.
  const auto fine = run(tinyLeaf());
  EXPECT_EQ(fine.status, "ok");
  EXPECT_GE(fine.objects.size(), 2u);
}

TEST_F(WorkBudgetTest, HostileParameterSetsGiveAnEmptyResultThatSaysWhy)
{
  // Before the budget: clusters alone ran > 130 s and grew to 13.7 GB with this set.
  tabletop::PipelineParams all = tinyLeaf();
  all.clusters.tolerance = 1.0;
  all.clusters.fold_angle_deg = 0.01;
  all.clusters.min_segment_size = 1;
  all.clusters.boundary_radius = 0.001;
  expectEmptyOverBudget(run(all), "neighbour pairs");

  // 35 s on one scene before: leaf 1 mm with a 1 m tolerance alone.
  tabletop::PipelineParams tol = tinyLeaf();
  tol.clusters.tolerance = 1.0;
  expectEmptyOverBudget(run(tol), "neighbour pairs");

  // Every point its own piece: the table of contacts between pieces is what is bounded.
  tabletop::PipelineParams pieces = tinyLeaf();
  pieces.clusters.fold_angle_deg = 0.01;
  pieces.clusters.min_segment_size = 1;
  pieces.clusters.boundary_radius = 0.001;
  expectEmptyOverBudget(run(pieces), "contacts between pieces");

  // All of it within bounded memory (the scene and the pipeline's buffers are ~100 MB).
  EXPECT_LT(peakRssMb(), 1500.0);

  // The budget is per frame: the next frame with default parameters is whole again.
  EXPECT_EQ(run(tabletop::PipelineParams()).status, "ok");
}

}  // namespace
