// Unit tests of tabletop::ViewFusion (no ROS master).
#include <gtest/gtest.h>
#include <tabletop_segmentation/fusion.h>

#include <cmath>
#include <limits>
#include <set>
#include <stdexcept>
#include <tuple>

namespace
{

using tabletop::FusionParams;
using tabletop::ViewFusion;

/// A square patch of n x n points at spacing `step` in the plane z = z0, starting at (x0, y0).
pcl::PointCloud<pcl::PointXYZRGB> patch(float x0, float y0, float z0, int n, float step, uint8_t r = 100)
{
  pcl::PointCloud<pcl::PointXYZRGB> c;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
    {
      pcl::PointXYZRGB p;
      p.x = x0 + i * step;
      p.y = y0 + j * step;
      p.z = z0;
      p.r = r;
      p.g = 50;
      p.b = 200;
      c.push_back(p);
    }
  return c;
}

std::set<std::tuple<long, long, long>> voxelsOf(const pcl::PointCloud<pcl::PointXYZRGB>& c, double leaf)
{
  std::set<std::tuple<long, long, long>> s;
  for (const auto& p : c)
    s.emplace(std::lround(std::floor(p.x / leaf)), std::lround(std::floor(p.y / leaf)),
              std::lround(std::floor(p.z / leaf)));
  return s;
}

FusionParams params(double leaf, int max_views)
{
  FusionParams p;
  p.leaf_size = leaf;
  p.max_views = max_views;
  return p;
}

TEST(Fusion, RejectsInvalidParameters)
{
  EXPECT_THROW(ViewFusion<pcl::PointXYZ>(params(0.0, 0)), std::invalid_argument);
  EXPECT_THROW(ViewFusion<pcl::PointXYZ>(params(-0.01, 0)), std::invalid_argument);
  EXPECT_THROW(ViewFusion<pcl::PointXYZ>(params(std::numeric_limits<double>::quiet_NaN(), 0)), std::invalid_argument);
  EXPECT_THROW(ViewFusion<pcl::PointXYZ>(params(0.01, -1)), std::invalid_argument);
  EXPECT_THROW(ViewFusion<pcl::PointXYZ>(params(0.01, 10001)), std::invalid_argument);
  EXPECT_NE(tabletop::checkFusionParams(params(2.0, 0)).find("leaf_size"), std::string::npos);
  EXPECT_TRUE(tabletop::checkFusionParams(params(0.01, 3)).empty());
  ViewFusion<pcl::PointXYZ> f(params(0.01, 2));
  EXPECT_THROW(f.setParams(params(0.0, 2)), std::invalid_argument);
  EXPECT_DOUBLE_EQ(f.params().leaf_size, 0.01);  // the old parameters stay
}

TEST(Fusion, EmptyAndAllNanViews)
{
  ViewFusion<pcl::PointXYZRGB> f(params(0.01, 0));
  pcl::PointCloud<pcl::PointXYZRGB> out;
  f.fused(out);
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(f.addView(pcl::PointCloud<pcl::PointXYZRGB>()), 0u);
  pcl::PointCloud<pcl::PointXYZRGB> nan(4, 3);
  for (auto& p : nan) p.x = p.y = p.z = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(f.addView(nan), 0u);
  EXPECT_EQ(f.viewCount(), 2u);
  f.fused(out);
  EXPECT_TRUE(out.empty());
  EXPECT_TRUE(out.is_dense);
}

TEST(Fusion, SameViewTwiceDoesNotPileUp)
{
  const auto view = patch(0.003f, 0.003f, 0.5f, 40, 0.002f);  // 8 cm square, 1600 points
  ViewFusion<pcl::PointXYZRGB> f(params(0.01, 0));
  pcl::PointCloud<pcl::PointXYZRGB> once, many;
  f.addView(view);
  f.fused(once);
  for (int i = 0; i < 9; ++i) f.addView(view);
  f.fused(many);
  EXPECT_EQ(f.viewCount(), 10u);
  EXPECT_EQ(f.pointCount(), 16000u);
  EXPECT_EQ(once.size(), voxelsOf(view, 0.01).size());
  ASSERT_EQ(many.size(), once.size());  // density stays that of one voxel grid
  for (std::size_t i = 0; i < once.size(); ++i)
  {
    EXPECT_NEAR(many[i].x, once[i].x, 1e-5);
    EXPECT_NEAR(many[i].y, once[i].y, 1e-5);
    EXPECT_NEAR(many[i].z, once[i].z, 1e-5);
  }
}

TEST(Fusion, PointIsTheMeanOfItsVoxel)
{
  pcl::PointCloud<pcl::PointXYZRGB> a, b;
  pcl::PointXYZRGB p;
  p.x = 0.101f;
  p.y = 0.201f;
  p.z = 0.301f;
  p.r = 10;
  p.g = 20;
  p.b = 30;
  a.push_back(p);
  p.x = 0.107f;
  p.y = 0.205f;
  p.z = 0.309f;
  p.r = 30;
  p.g = 40;
  p.b = 51;
  b.push_back(p);
  ViewFusion<pcl::PointXYZRGB> f(params(0.01, 0));
  f.addView(a);
  f.addView(b);
  pcl::PointCloud<pcl::PointXYZRGB> out;
  f.fused(out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_NEAR(out[0].x, 0.104, 1e-6);
  EXPECT_NEAR(out[0].y, 0.203, 1e-6);
  EXPECT_NEAR(out[0].z, 0.305, 1e-6);
  EXPECT_EQ(out[0].r, 20);
  EXPECT_EQ(out[0].g, 30);
  EXPECT_EQ(out[0].b, 41);  // 40.5 rounds away from zero
}

TEST(Fusion, NegativeCoordinatesFloorIntoTheirOwnVoxel)
{
  pcl::PointCloud<pcl::PointXYZ> c;
  c.push_back(pcl::PointXYZ(-0.001f, 0.f, 0.f));
  c.push_back(pcl::PointXYZ(0.001f, 0.f, 0.f));
  ViewFusion<pcl::PointXYZ> f(params(0.01, 0));
  f.addView(c);
  pcl::PointCloud<pcl::PointXYZ> out;
  f.fused(out);
  EXPECT_EQ(out.size(), 2u);  // -0.001 and 0.001 are in different cells (no truncation towards zero)
}

TEST(Fusion, ViewsFromDifferentSidesAreUnited)
{
  // Two faces of a box seen from opposite sides: the fused cloud has both.
  pcl::PointCloud<pcl::PointXYZRGB> front = patch(0.0f, 0.0f, 0.0f, 20, 0.005f);
  pcl::PointCloud<pcl::PointXYZRGB> back = patch(0.0f, 0.0f, 0.2f, 20, 0.005f);
  ViewFusion<pcl::PointXYZRGB> f(params(0.01, 0));
  pcl::PointCloud<pcl::PointXYZRGB> one, both;
  f.addView(front);
  f.fused(one);
  f.addView(back);
  f.fused(both);
  EXPECT_EQ(both.size(), 2 * one.size());
  int low = 0, high = 0;
  for (const auto& p : both) (p.z < 0.1f ? low : high)++;
  EXPECT_EQ(low, high);
}

TEST(Fusion, SlidingWindowKeepsTheLastViews)
{
  ViewFusion<pcl::PointXYZI> f(params(0.01, 2));
  for (int i = 0; i < 5; ++i)
  {
    pcl::PointCloud<pcl::PointXYZI> c;
    pcl::PointXYZI p;
    p.x = 0.05f + i;  // one point per view, 1 m apart
    p.y = p.z = 0.05f;
    p.intensity = static_cast<float>(i);
    c.push_back(p);
    f.addView(c);
  }
  EXPECT_EQ(f.viewCount(), 2u);
  EXPECT_EQ(f.pointCount(), 2u);
  pcl::PointCloud<pcl::PointXYZI> out;
  f.fused(out);
  ASSERT_EQ(out.size(), 2u);
  std::set<float> intensities{out[0].intensity, out[1].intensity};
  EXPECT_EQ(intensities, (std::set<float>{3.f, 4.f}));
  f.reset();
  EXPECT_EQ(f.viewCount(), 0u);
  f.fused(out);
  EXPECT_TRUE(out.empty());
}

TEST(Fusion, AllSinceResetAndParameterChanges)
{
  ViewFusion<pcl::PointXYZ> f(params(0.01, 0));
  pcl::PointCloud<pcl::PointXYZ> c;
  c.push_back(pcl::PointXYZ(0.05f, 0.05f, 0.05f));
  for (int i = 0; i < 20; ++i) f.addView(c);
  EXPECT_EQ(f.viewCount(), 20u);
  f.setParams(params(0.01, 0));  // unchanged: keeps the views
  EXPECT_EQ(f.viewCount(), 20u);
  f.setParams(params(0.02, 0));  // a new grid drops them
  EXPECT_EQ(f.viewCount(), 0u);
  f.setParams(params(0.02, 3));
  for (int i = 0; i < 3; ++i) f.addView(c);
  f.setParams(params(0.02, 5));  // a larger window keeps them
  EXPECT_EQ(f.viewCount(), 3u);
  f.setParams(params(0.02, 2));  // a smaller one drops them
  EXPECT_EQ(f.viewCount(), 0u);
}

TEST(Fusion, FarPointsAreSkipped)
{
  pcl::PointCloud<pcl::PointXYZ> c;
  c.push_back(pcl::PointXYZ(1e9f, 0.f, 0.f));
  c.push_back(pcl::PointXYZ(0.f, -1e9f, 0.f));
  c.push_back(pcl::PointXYZ(std::numeric_limits<float>::infinity(), 0.f, 0.f));
  c.push_back(pcl::PointXYZ(1.f, 2.f, 3.f));
  ViewFusion<pcl::PointXYZ> f(params(0.001, 0));
  EXPECT_EQ(f.addView(c), 1u);
  pcl::PointCloud<pcl::PointXYZ> out;
  f.fused(out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_FLOAT_EQ(out[0].z, 3.f);
}

TEST(Fusion, DeterministicOrder)
{
  auto a = patch(0.0f, 0.0f, 0.0f, 30, 0.004f);
  auto b = patch(0.05f, 0.02f, 0.01f, 30, 0.004f);
  ViewFusion<pcl::PointXYZRGB> f1(params(0.01, 0)), f2(params(0.01, 3));
  f1.addView(a);
  f1.addView(b);
  f2.addView(b);
  f2.addView(a);
  pcl::PointCloud<pcl::PointXYZRGB> o1, o2;
  f1.fused(o1);
  f2.fused(o2);
  ASSERT_EQ(o1.size(), o2.size());
  for (std::size_t i = 0; i < o1.size(); ++i)
  {
    EXPECT_NEAR(o1[i].x, o2[i].x, 1e-6);
    EXPECT_NEAR(o1[i].y, o2[i].y, 1e-6);
    EXPECT_NEAR(o1[i].z, o2[i].z, 1e-6);
  }
}

}  // namespace
