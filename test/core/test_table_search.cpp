// The plane search: RANSAC's clamped iteration estimate, independence of the seed, and the choice
// of the table among several planes (findTablePlane).
#include <gtest/gtest.h>
#include <tabletop_segmentation/table_search.h>

#include <climits>
#include <random>

#include "core/ransac_iterations.h"

namespace
{

using Cloud = pcl::PointCloud<pcl::PointNormal>;

void addPoint(Cloud& c, float x, float y, float z, float nx, float ny, float nz)
{
  pcl::PointNormal p;
  p.x = x, p.y = y, p.z = z;
  p.normal_x = nx, p.normal_y = ny, p.normal_z = nz;
  c.push_back(p);
}

/// A horizontal patch (up = -y) at camera height y, spacing 1 cm.
void addPatch(Cloud& c, float x0, float x1, float z0, float z1, float y)
{
  for (float x = x0; x <= x1 + 1e-6f; x += 0.01f)
    for (float z = z0; z <= z1 + 1e-6f; z += 0.01f) addPoint(c, x, y, z, 0.f, -1.f, 0.f);
}

tabletop::PlaneParams fixedUp()
{
  tabletop::PlaneParams p;
  p.axis_mode = "fixed";
  p.axis_x = 0, p.axis_y = -1, p.axis_z = 0;
  return p;
}

TEST(RansacIterations, ClampedForModelsWithAlmostNoInliers)
{
  // 3 points from a 1e-6 inlier ratio ask for ~4.6e18 iterations, far beyond an int.
  for (double r : {1e-4, 1e-6, 1e-9, 1e-300, 0.0})
  {
    EXPECT_EQ(tabletop::detail::ransacIterationsNeeded(r, 0.99, 3, 200), 200) << "ratio " << r;
    EXPECT_EQ(tabletop::detail::ransacIterationsNeeded(r, 0.99999, 3, INT_MAX), INT_MAX) << "ratio " << r;
  }
  const int n = tabletop::detail::ransacIterationsNeeded(1e-2, 0.99999, 3, INT_MAX);  // log(1e-5) / -1e-6
  EXPECT_GT(n, 11500000);
  EXPECT_LT(n, 11520000);
  // The usual case is unchanged: log(0.01) / log(1 - 0.5^3) = 34.5.
  EXPECT_EQ(tabletop::detail::ransacIterationsNeeded(0.5, 0.99, 3, 200), 35);
  EXPECT_EQ(tabletop::detail::ransacIterationsNeeded(1.0, 0.99, 3, 200), 1);
  EXPECT_EQ(tabletop::detail::ransacIterationsNeeded(0.999, 0.99, 3, 200), 1);
}

TEST(TablePlane, SameTableForEverySeedAmongClutter)
{
  // A table that is a small share of the points (about 13 %), among points with random normals:
  // a first random model has almost no inliers, and the search must go on and find the table.
  Cloud c;
  addPatch(c, -0.3f, 0.3f, 1.0f, 1.4f, 0.4f);  // 61 x 41 = 2501 points
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  for (int i = 0; i < 17000; ++i)
  {
    Eigen::Vector3f n(u(rng), u(rng), u(rng));
    if (n.norm() < 1e-3f) continue;
    n.normalize();
    addPoint(c, u(rng), u(rng) * 0.5f, 1.5f + u(rng), n.x(), n.y(), n.z());
  }
  tabletop::PlaneParams p = fixedUp();
  tabletop::TablePlane first;
  for (int seed = 0; seed <= 30; ++seed)
  {
    p.seed = seed;
    const tabletop::TablePlane t = tabletop::segmentTablePlane(c, p);
    ASSERT_TRUE(t.found) << "seed " << seed << ": " << t.reason;
    EXPECT_GT(t.coefficients.head<3>().dot(Eigen::Vector3f(0, -1, 0)), 0.9999f) << "seed " << seed;
    EXPECT_NEAR(t.coefficients[3], 0.4f, 0.002f) << "seed " << seed;  // -y + 0.4 = 0 at y = 0.4
    EXPECT_GE(t.inliers.size(), 2501u) << "seed " << seed;
    if (seed == 0)
      first = t;
    else
      EXPECT_LT(std::fabs(static_cast<long>(t.inliers.size()) - static_cast<long>(first.inliers.size())), 20)
          << "seed " << seed;
  }
}

TEST(TablePlane, SeveralPlanesLargestFirst)
{
  Cloud c;
  addPatch(c, -1.2f, -0.4f, 1.0f, 1.8f, 0.3f);  // 81 x 81
  addPatch(c, 0.4f, 1.0f, 1.0f, 1.5f, 0.5f);    // 61 x 51
  const std::vector<tabletop::TablePlane> planes = tabletop::segmentTablePlanes(c, fixedUp(), 3);
  ASSERT_EQ(planes.size(), 2u);
  EXPECT_EQ(planes[0].inliers.size(), 81u * 81u);
  EXPECT_EQ(planes[1].inliers.size(), 61u * 51u);
  EXPECT_NEAR(planes[0].coefficients[3], 0.3f, 1e-3f);
  EXPECT_NEAR(planes[1].coefficients[3], 0.5f, 1e-3f);
}

/// An empty counter (the largest plane) beside a smaller table with a box on it.
Cloud counterAndTable(bool box)
{
  Cloud c;
  addPatch(c, -1.2f, -0.4f, 1.0f, 1.8f, 0.3f);  // the counter: 6561 points, nothing on it
  addPatch(c, 0.4f, 1.0f, 1.0f, 1.5f, 0.5f);    // the table: 3111 points
  if (box)
  {
    addPatch(c, 0.6f, 0.7f, 1.2f, 1.3f, 0.35f);  // the box's top, 15 cm above the table
    for (float x = 0.6f; x <= 0.7f + 1e-6f; x += 0.01f)
      for (float y = 0.36f; y < 0.5f; y += 0.01f) addPoint(c, x, y, 1.2f, 0.f, 0.f, -1.f);  // its front face
  }
  return c;
}

TEST(FindTablePlane, TriesTheNextPlaneWhenTheLargestHasNothingOnIt)
{
  tabletop::PipelineParams P;
  P.plane = fixedUp();
  const tabletop::TablePlane t = tabletop::findTablePlane(counterAndTable(true), P);
  ASSERT_TRUE(t.found) << t.reason;
  EXPECT_NEAR(t.coefficients[3], 0.5f, 1e-3f);
  EXPECT_EQ(t.inliers.size(), 61u * 51u);

  // Nothing anywhere: the largest plane is the (empty) table.
  const tabletop::TablePlane empty = tabletop::findTablePlane(counterAndTable(false), P);
  ASSERT_TRUE(empty.found);
  EXPECT_NEAR(empty.coefficients[3], 0.3f, 1e-3f);
}

TEST(FindTablePlane, LidOfABigBoxIsNotTheTable)
{
  // A box whose lid has more points than the visible table around it, with something on the lid:
  // the lid stands in the table's prism, so the table is the lower plane.
  Cloud c;
  addPatch(c, -0.5f, 0.5f, 1.0f, 1.3f, 0.5f);    // table: 101 x 31 = 3131
  addPatch(c, -0.4f, 0.4f, 1.0f, 1.55f, 0.2f);   // lid 30 cm up: 81 x 56 = 4536 (the table under it hidden)
  addPatch(c, -0.05f, 0.05f, 1.2f, 1.3f, 0.1f);  // a small box on the lid
  addPatch(c, -0.5f, -0.4f, 1.3f, 1.6f, 0.5f);   // table beside the box
  addPatch(c, 0.4f, 0.5f, 1.3f, 1.6f, 0.5f);
  tabletop::PipelineParams P;
  P.plane = fixedUp();
  const tabletop::TablePlane t = tabletop::findTablePlane(c, P);
  ASSERT_TRUE(t.found) << t.reason;
  EXPECT_NEAR(t.coefficients[3], 0.5f, 1e-3f);
}

TEST(FindTablePlane, BadInputGivesNoTableWithAReason)
{
  tabletop::PipelineParams P;
  const tabletop::TablePlane t = tabletop::findTablePlane(Cloud(), P);
  EXPECT_FALSE(t.found);
  EXPECT_FALSE(t.reason.empty());
}

}  // namespace
