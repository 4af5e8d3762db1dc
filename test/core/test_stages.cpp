#include <gtest/gtest.h>
#include <tabletop_segmentation/pipeline.h>
#include <tabletop_segmentation/stages.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <thread>

#include "core/eigen3.h"
#include "core/geometry2d.h"
#include "core/grid.h"
#include "core/parallel.h"
#include "core/plane_distance.h"
#include "synthetic.h"
#if defined(__linux__)
#include <malloc.h>
#include <pthread.h>
#include <sched.h>
#include <unistd.h>
#endif
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <stdexcept>

namespace
{

using Cloud = pcl::PointCloud<pcl::PointXYZRGB>;
using CloudN = pcl::PointCloud<pcl::PointXYZRGBNormal>;

double angleDeg(const Eigen::Vector3f& a, const Eigen::Vector3f& b)
{
  return std::acos(std::min(1.f, std::fabs(a.normalized().dot(b.normalized())))) * 180.0 / M_PI;
}

Cloud planeGrid(float spacing, int n, float z = 1.f)
{
  Cloud c;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
    {
      pcl::PointXYZRGB p;
      p.x = i * spacing;
      p.y = j * spacing;
      p.z = z;
      p.r = 10, p.g = 20, p.b = 30;
      c.push_back(p);
    }
  return c;
}

}  // namespace

TEST(VoxelGrid, AveragesPointsAndColorsPerVoxel)
{
  Cloud c;
  auto add = [&](float x, float y, float z, uint8_t r)
  {
    pcl::PointXYZRGB p;
    p.x = x, p.y = y, p.z = z, p.r = r, p.g = 0, p.b = 0;
    c.push_back(p);
  };
  add(0.001f, 0.001f, 0.001f, 100);
  add(0.003f, 0.003f, 0.003f, 200);
  add(0.015f, 0.001f, 0.001f, 50);
  add(std::numeric_limits<float>::quiet_NaN(), 0, 0, 0);
  tabletop::VoxelGridResult<pcl::PointXYZRGB> r;
  tabletop::voxelGrid(c, tabletop::VoxelGridParams(), r);
  ASSERT_EQ(r.cloud.size(), 2u);
  EXPECT_NEAR(r.cloud[0].x, 0.002f, 1e-6f);
  EXPECT_EQ(r.cloud[0].r, 150);
  EXPECT_EQ(r.cloud[1].r, 50);
  EXPECT_EQ(r.point_to_voxel, (std::vector<int>{0, 0, 1, -1}));
  EXPECT_EQ(r.invalid_points, 1u);

  tabletop::VoxelGridParams p;
  p.min_points_per_voxel = 2;
  tabletop::voxelGrid(c, p, r);
  ASSERT_EQ(r.cloud.size(), 1u);
  EXPECT_EQ(r.point_to_voxel, (std::vector<int>{0, 0, -1, -1}));
}

// Cut into bands on several threads, the voxel grid gives the voxels of one band: the same voxels
// in the same order, the same point-to-voxel map and colours, centroids equal to float rounding;
// organized or not, with and without a minimum point count.
TEST(VoxelGrid, BandsOnThreadsGiveTheSameVoxels)
{
  const auto scene = tabletop_test::render(tabletop_test::tableFrame(25.f),
                                           {{0.f, 0.f, 0.1f, 0.1f, 0.15f}, {0.2f, 0.1f, 0.08f, 0.12f, 0.2f}}, 0.003f);
  Cloud flat = scene.cloud;
  flat.width = static_cast<uint32_t>(flat.size());
  flat.height = 1;
  for (const Cloud* input : {&scene.cloud, static_cast<const Cloud*>(&flat)})
    for (const int min_points : {1, 3})
    {
      tabletop::VoxelGridParams p;
      p.min_points_per_voxel = min_points;
      p.num_threads = 1;
      tabletop::VoxelGridResult<pcl::PointXYZRGB> one;
      tabletop::voxelGrid(*input, p, one);
      ASSERT_GT(one.cloud.size(), 1000u);
      for (const int threads : {2, 3, 8, 0})
      {
        p.num_threads = threads;
        tabletop::VoxelGridResult<pcl::PointXYZRGB> many;
        tabletop::voxelGrid(*input, p, many);
        const std::string what = std::to_string(threads) + " threads, height " + std::to_string(input->height) +
                                 ", min points " + std::to_string(min_points);
        ASSERT_EQ(many.cloud.size(), one.cloud.size()) << what;
        EXPECT_EQ(many.invalid_points, one.invalid_points) << what;
        EXPECT_TRUE(many.point_to_voxel == one.point_to_voxel) << what;
        std::size_t differ = 0;
        for (std::size_t v = 0; v < one.cloud.size(); ++v)
        {
          const auto &a = one.cloud[v], &b = many.cloud[v];
          differ += (std::abs(a.x - b.x) > 1e-6f || std::abs(a.y - b.y) > 1e-6f || std::abs(a.z - b.z) > 1e-6f ||
                     a.rgba != b.rgba)
                        ? 1
                        : 0;
        }
        EXPECT_EQ(differ, 0u) << what;
      }
    }
}

TEST(VoxelGrid, TinyLeafOverHugeExtentDoesNotOverflow)
{
  // 1 mm voxels over a 2 km extent: 2e6 cells per axis, more than fit a packed 21-bit index.
  Cloud c;
  for (float x : {-1000.f, 0.f, 1000.f})
  {
    pcl::PointXYZRGB p;
    p.x = x, p.y = x, p.z = x;
    c.push_back(p);
  }
  pcl::PointXYZRGB huge;
  huge.x = 1e30f, huge.y = 0, huge.z = 0;  // cell index beyond 32 bits: dropped, counted
  c.push_back(huge);
  tabletop::VoxelGridParams p;
  p.leaf_x = p.leaf_y = p.leaf_z = 0.001;
  tabletop::VoxelGridResult<pcl::PointXYZRGB> r;
  tabletop::voxelGrid(c, p, r);
  EXPECT_EQ(r.cloud.size(), 3u);
  EXPECT_EQ(r.invalid_points, 1u);
  EXPECT_EQ(r.point_to_voxel[3], -1);
}

TEST(CropBox, BoxNegativeAndKeepOrganized)
{
  Cloud c = planeGrid(0.1f, 10);  // x, y in [0, 0.9]
  c.width = 10;
  c.height = 10;
  tabletop::CropParams p;
  p.min_x = 0.25, p.max_x = 0.55;
  const auto inside = tabletop::cropBoxIndices(c, p);
  EXPECT_EQ(inside.size(), 30u);  // x = 0.3, 0.4, 0.5
  p.negative = true;
  EXPECT_EQ(tabletop::cropBoxIndices(c, p).size(), 70u);
  p.negative = false;
  p.keep_organized = true;
  Cloud out;
  tabletop::cropBox(c, p, out);
  EXPECT_EQ(out.width, 10u);
  EXPECT_EQ(out.height, 10u);
  EXPECT_TRUE(std::isnan(out.at(0, 0).x));
  EXPECT_FLOAT_EQ(out[inside[0]].x, c[inside[0]].x);
}

TEST(Normals, PlaneNormalsFaceTheViewpoint)
{
  for (const std::string method : {"grid", "radius", "knn"})
  {
    Cloud c = planeGrid(0.005f, 40, 1.f);  // plane z = 1, viewpoint at the origin
    tabletop::NormalParams p;
    p.method = method;
    CloudN n;
    tabletop::estimateNormals(c, p, n);
    ASSERT_EQ(n.size(), c.size());
    int valid = 0;
    for (const auto& q : n)
    {
      if (!std::isfinite(q.normal_z)) continue;
      ++valid;
      EXPECT_LT(q.normal_z, -0.9999f) << method;  // towards the origin
    }
    EXPECT_EQ(valid, static_cast<int>(c.size())) << method;
    EXPECT_EQ(n[5].r, 10);  // color carried over
  }
}

TEST(Normals, IsolatedPointGetsNaN)
{
  Cloud c = planeGrid(0.005f, 10);
  pcl::PointXYZRGB far;
  far.x = far.y = 5, far.z = 5;
  c.push_back(far);
  CloudN n;
  tabletop::estimateNormals(c, tabletop::NormalParams(), n);
  EXPECT_TRUE(std::isnan(n.back().normal_x));
}

// A table with two boxes, rendered at 2 mm: the scene of the normals tests below.
tabletop_test::Scene twoBoxScene()
{
  return tabletop_test::render(tabletop_test::tableFrame(20.f),
                               {{0.f, 0.f, 0.1f, 0.1f, 0.15f}, {0.25f, 0.1f, 0.08f, 0.12f, 0.2f}}, 0.002f);
}

// The grid normals cut their cells among threads; every normal must be the one a single thread
// computes, bit for bit, for any thread count (and the surface-search variant too).
TEST(Normals, ThreadCountDoesNotChangeTheResult)
{
  const auto scene = twoBoxScene();
  tabletop::VoxelGridResult<pcl::PointXYZRGB> v;
  tabletop::voxelGrid(scene.cloud, tabletop::VoxelGridParams(), v);
  ASSERT_GT(v.cloud.size(), 1000u);
  for (const bool full_surface : {false, true})
  {
    tabletop::NormalParams p;
    p.use_full_resolution_surface = full_surface;
    p.num_threads = 1;
    CloudN one;
    tabletop::estimateNormals(v.cloud, p, one, &scene.cloud);
    int finite = 0;
    for (const auto& q : one) finite += std::isfinite(q.normal_x) ? 1 : 0;
    EXPECT_GT(finite, static_cast<int>(v.cloud.size()) * 9 / 10);
    for (const int threads : {2, 3, 8, 0})
    {
      p.num_threads = threads;
      CloudN many;
      tabletop::estimateNormals(v.cloud, p, many, &scene.cloud);
      ASSERT_EQ(many.size(), one.size());
      std::size_t differ = 0;
      for (std::size_t i = 0; i < one.size(); ++i)
      {
        const float a[4] = {one[i].normal_x, one[i].normal_y, one[i].normal_z, one[i].curvature};
        const float b[4] = {many[i].normal_x, many[i].normal_y, many[i].normal_z, many[i].curvature};
        differ += std::memcmp(a, b, sizeof(a)) != 0 ? 1 : 0;
      }
      EXPECT_EQ(differ, 0u) << threads << " threads, full-resolution surface " << full_surface;
    }
  }
}

// The grid method is PCL's radius search made cheap (cells of the radius's size, each neighbourhood
// gathered once): same neighbours, same covariance, so the same normals as the kd-tree "radius"
// method up to float rounding, on the downsampled cloud itself and against the full-resolution
// surface.
TEST(Normals, GridMatchesKdTreeRadiusSearch)
{
  const auto scene = twoBoxScene();
  tabletop::VoxelGridResult<pcl::PointXYZRGB> v;
  tabletop::voxelGrid(scene.cloud, tabletop::VoxelGridParams(), v);
  ASSERT_GT(v.cloud.size(), 1000u);
  for (const bool full_surface : {false, true})
  {
    tabletop::NormalParams p;
    p.use_full_resolution_surface = full_surface;
    p.method = "grid";
    CloudN grid, kd;
    tabletop::estimateNormals(v.cloud, p, grid, &scene.cloud);
    p.method = "radius";
    tabletop::estimateNormals(v.cloud, p, kd, &scene.cloud);
    ASSERT_EQ(grid.size(), kd.size());
    std::size_t both = 0, agree = 0, only_one = 0;
    for (std::size_t i = 0; i < grid.size(); ++i)
    {
      const bool g = std::isfinite(grid[i].normal_x), k = std::isfinite(kd[i].normal_x);
      if (g != k)
      {
        ++only_one;
        continue;
      }
      if (!g) continue;
      ++both;
      const Eigen::Vector3f a(grid[i].normal_x, grid[i].normal_y, grid[i].normal_z);
      const Eigen::Vector3f b(kd[i].normal_x, kd[i].normal_y, kd[i].normal_z);
      agree +=
          (a.dot(b) > std::cos(0.5 * M_PI / 180.0) && std::fabs(grid[i].curvature - kd[i].curvature) < 1e-3f) ? 1 : 0;
    }
    EXPECT_GT(both, v.cloud.size() * 9 / 10) << "full-resolution surface " << full_surface;
    EXPECT_LE(only_one, v.cloud.size() / 1000) << "full-resolution surface " << full_surface;
    EXPECT_GE(agree, both * 998 / 1000) << "full-resolution surface " << full_surface;
  }
}

// parallelFor runs every task exactly once whatever the thread count, hands the first exception to
// the caller after all tasks ran, and two callers at once both finish (one on its own thread).
TEST(Parallel, EveryTaskOnceErrorsReachTheCallerConcurrentCallsFinish)
{
  for (const int threads : {1, 2, 5})
  {
    std::vector<std::atomic<int>> runs(37);
    tabletop::detail::parallelFor(threads, 37, [&](int t) { runs[t].fetch_add(1); });
    for (std::size_t t = 0; t < runs.size(); ++t)
      EXPECT_EQ(runs[t].load(), 1) << "task " << t << ", " << threads << " threads";
  }
  std::atomic<int> ran{0};
  EXPECT_THROW(tabletop::detail::parallelFor(2, 10,
                                             [&](int t)
                                             {
                                               ran.fetch_add(1);
                                               if (t == 3) throw std::runtime_error("task 3");
                                             }),
               std::runtime_error);
  EXPECT_EQ(ran.load(), 10);
  EXPECT_EQ(tabletop::detail::resolveThreads(3), 3);
  EXPECT_GE(tabletop::detail::resolveThreads(0), 1);

  std::atomic<long> sum{0};
  auto caller = [&]
  {
    for (int round = 0; round < 200; ++round) tabletop::detail::parallelFor(2, 8, [&](int t) { sum.fetch_add(t + 1); });
  };
  std::thread a(caller), b(caller);
  a.join();
  b.join();
  EXPECT_EQ(sum.load(), 2L * 200 * 36);
}

// The pool's helpers run off the caller's CPU: with the caller pinned to one CPU, no task a helper
// ran may have run on it (a helper queued on the caller's CPU waits for the caller, and the stage
// runs at one thread's speed: the scheduler did that to a third of the normals' calls at 30 Hz).
TEST(Parallel, HelpersRunOffTheCallersCpu)
{
#if defined(__linux__)
  cpu_set_t process;
  CPU_ZERO(&process);
  ASSERT_EQ(sched_getaffinity(getpid(), sizeof process, &process), 0);
  if (CPU_COUNT(&process) < 2) GTEST_SKIP() << "one CPU";
  int first = 0;
  while (!CPU_ISSET(first, &process)) ++first;
  std::atomic<int> on_caller_cpu{0}, by_helpers{0};
  std::thread caller(
      [&]
      {
        cpu_set_t one;
        CPU_ZERO(&one);
        CPU_SET(first, &one);
        ASSERT_EQ(pthread_setaffinity_np(pthread_self(), sizeof one, &one), 0);
        const std::thread::id me = std::this_thread::get_id();
        for (int round = 0; round < 50; ++round)
          tabletop::detail::parallelFor(2, 16,
                                        [&](int)
                                        {
                                          const auto until =
                                              std::chrono::steady_clock::now() + std::chrono::microseconds(200);
                                          while (std::chrono::steady_clock::now() < until)
                                          {
                                          }
                                          if (std::this_thread::get_id() != me)
                                          {
                                            by_helpers.fetch_add(1);
                                            if (sched_getcpu() == first) on_caller_cpu.fetch_add(1);
                                          }
                                        });
      });
  caller.join();
  EXPECT_GT(by_helpers.load(), 0);
  EXPECT_EQ(on_caller_cpu.load(), 0) << "of " << by_helpers.load() << " tasks run by helpers";
#else
  GTEST_SKIP() << "Linux only";
#endif
}

// The normals' eigen solver without trigonometry is at least as accurate as PCL's eigen33, against
// Eigen's iterative solver in double precision: the smallest eigenvalue, and (up to sign) its
// eigenvector wherever that is defined (the two smallest eigenvalues apart), on covariances of noisy
// planes, lines, exact planes and blobs, over 9 orders of magnitude of scale.
TEST(Normals, EigenSolverIsAsAccurateAsPclEigen33)
{
  std::mt19937 rng(7);
  std::normal_distribution<float> g(0.f, 1.f);
  int checked_vectors = 0;
  for (int trial = 0; trial < 20000; ++trial)
  {
    // Points with per-axis spreads s (some zero) in a random rotation.
    Eigen::Vector3f s(std::abs(g(rng)), std::abs(g(rng)), std::abs(g(rng)));
    const int kind = trial % 5;
    if (kind == 0)
      s.z() *= 1e-3f;  // plane
    else if (kind == 1)
      s.y() *= 1e-2f, s.z() *= 1e-2f;  // line
    else if (kind == 2)
      s.z() = 0.f;  // exact plane
    else if (kind == 3)
      s = Eigen::Vector3f::Constant(1.f);  // isotropic
    const Eigen::Matrix3f R = Eigen::Quaternionf(g(rng), g(rng), g(rng), g(rng)).normalized().toRotationMatrix();
    const float scale = std::pow(10.f, static_cast<float>(trial % 9) - 6.f);
    Eigen::Matrix3f cov = Eigen::Matrix3f::Zero();
    for (int k = 0; k < 30; ++k)
    {
      const Eigen::Vector3f p = scale * (R * Eigen::Vector3f(s.x() * g(rng), s.y() * g(rng), s.z() * g(rng)));
      cov += p * p.transpose();
    }
    cov /= 30.f;
    float v_pcl, v_ours;
    Eigen::Vector3f n_pcl, n_ours;
    pcl::eigen33(cov, v_pcl, n_pcl);
    tabletop::detail::smallestEigen(cov, v_ours, n_ours);
    // Reference: Eigen's iterative solver in double precision.
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> exact(cov.cast<double>());
    const Eigen::Vector3d ev = exact.eigenvalues();
    const double err_pcl = std::abs(v_pcl - ev[0]), err_ours = std::abs(v_ours - ev[0]);
    ASSERT_LE(err_ours, std::max(2.0 * err_pcl, 1e-6 * ev[2]))
        << "trial " << trial << ", eigenvalues " << ev.transpose();
    ASSERT_NEAR(n_ours.norm(), 1.f, 1e-5f) << "trial " << trial;
    // The eigenvector is defined when the smallest eigenvalue is separated from the next one.
    if (ev[1] - ev[0] > 1e-3 * ev[2])
    {
      ++checked_vectors;
      const Eigen::Vector3d e = exact.eigenvectors().col(0);
      ASSERT_GT(std::abs(n_ours.cast<double>().dot(e)), 1.0 - 1e-5)
          << "trial " << trial << ", eigenvalues " << ev.transpose();
    }
  }
  EXPECT_GT(checked_vectors, 10000);
}

TEST(TablePlane, FindsTiltedTableWithoutHandSetAxis)
{
  // 40 degrees from the camera's -y: a fixed -y axis with 15 degrees finds nothing, auto finds it.
  const auto scene = tabletop_test::render(tabletop_test::tableFrame(40.f), {{0.f, 0.f, 0.1f, 0.1f, 0.15f}}, 0.002f);
  tabletop::VoxelGridResult<pcl::PointXYZRGB> v;
  tabletop::voxelGrid(scene.cloud, tabletop::VoxelGridParams(), v);
  CloudN n;
  tabletop::estimateNormals(v.cloud, tabletop::NormalParams(), n);

  tabletop::PlaneParams p;
  const tabletop::TablePlane t = tabletop::segmentTablePlane(n, p);
  ASSERT_TRUE(t.found) << t.reason;
  EXPECT_EQ(t.axis_source, "estimated");
  EXPECT_LT(angleDeg(t.coefficients.head<3>(), scene.up), 1.0);
  EXPECT_GT(t.coefficients.head<3>().dot(scene.up), 0.f);  // oriented up
  EXPECT_GT(t.inliers.size(), 1000u);

  p.axis_mode = "fixed";
  p.angle_tolerance_deg = 15;
  const tabletop::TablePlane fixed = tabletop::segmentTablePlane(n, p);
  EXPECT_FALSE(fixed.found);
  EXPECT_FALSE(fixed.reason.empty());

  // Same seed, same result; the axis from a target frame (fixed, right axis) works too.
  p.axis_mode = "auto";
  const tabletop::TablePlane again = tabletop::segmentTablePlane(n, tabletop::PlaneParams());
  EXPECT_EQ(again.inliers, t.inliers);
  p.axis_mode = "fixed";
  p.axis_x = scene.up.x(), p.axis_y = scene.up.y(), p.axis_z = scene.up.z();
  const tabletop::TablePlane given = tabletop::segmentTablePlane(n, p);
  ASSERT_TRUE(given.found);
  EXPECT_EQ(given.axis_source, "fixed");
  EXPECT_LT(angleDeg(given.coefficients.head<3>(), scene.up), 1.0);
}

TEST(TableHull, ScaleAndPaddingChangeTheSize)
{
  Cloud c = planeGrid(0.01f, 51, 1.f);  // 0.5 x 0.5 m square at z = 1
  CloudN n;
  tabletop::estimateNormals(c, tabletop::NormalParams(), n);
  tabletop::TablePlane plane;
  plane.found = true;
  plane.coefficients = Eigen::Vector4f(0, 0, -1, 1);  // z = 1, up towards the origin
  std::vector<int> all(n.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  tabletop::HullParams hp;
  tabletop::TableHull h = tabletop::computeTableHull(n, all, plane, hp);
  ASSERT_TRUE(h.valid());
  EXPECT_EQ(h.vertices.size(), 4u);
  EXPECT_NEAR(h.size.x(), 0.5f, 1e-4f);
  EXPECT_NEAR(h.size.y(), 0.5f, 1e-4f);
  EXPECT_NEAR(h.pose.translation().x(), 0.25f, 1e-4f);
  EXPECT_GT(h.pose.linear().col(2).dot(Eigen::Vector3f(0, 0, -1)), 0.999f);
  hp.scale = 0.5;
  EXPECT_NEAR(tabletop::computeTableHull(n, all, plane, hp).size.x(), 0.25f, 1e-4f);
  hp.scale = 1.0;
  hp.padding = 0.1;
  EXPECT_NEAR(tabletop::computeTableHull(n, all, plane, hp).size.x(), 0.7f, 1e-3f);

  // The chain's prism stage rebuilds the same plane and frame from the vertices alone.
  tabletop::TablePlane p2;
  tabletop::TableHull h2;
  ASSERT_TRUE(tabletop::tableFromHullVertices(h.vertices, p2, h2));
  EXPECT_GT(p2.coefficients.head<3>().dot(plane.coefficients.head<3>()), 0.9999f);
  EXPECT_NEAR(p2.coefficients[3], 1.f, 1e-4f);
  EXPECT_NEAR(h2.size.x(), h.size.x(), 1e-4f);

  EXPECT_FALSE(tabletop::computeTableHull(n, std::vector<int>{0, 1}, plane, tabletop::HullParams()).valid());
}

TEST(Prism, KeepsPointsAboveTheTableInsideTheHull)
{
  Cloud c = planeGrid(0.01f, 51, 1.f);
  CloudN n;
  tabletop::estimateNormals(c, tabletop::NormalParams(), n);
  tabletop::TablePlane plane;
  plane.found = true;
  plane.coefficients = Eigen::Vector4f(0, 0, -1, 1);
  std::vector<int> all(n.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  const tabletop::TableHull hull = tabletop::computeTableHull(n, all, plane, tabletop::HullParams());
  CloudN q;
  auto add = [&](float x, float y, float z)
  {
    pcl::PointXYZRGBNormal p;
    p.x = x, p.y = y, p.z = z;
    q.push_back(p);
  };
  add(0.2f, 0.2f, 0.95f);   // 5 cm above: in
  add(0.2f, 0.2f, 1.05f);   // below the table: out
  add(0.2f, 0.2f, 0.995f);  // 5 mm: below height_min
  add(0.9f, 0.2f, 0.95f);   // outside the hull
  add(0.2f, 0.2f, 0.2f);    // 80 cm: above height_max
  EXPECT_EQ(tabletop::extractPrism(q, plane, hull, tabletop::PrismParams()), (std::vector<int>{0}));
}

TEST(Clusters, SeparatesBlobsAndFiltersBySize)
{
  CloudN c;
  auto blob = [&](float x0, int n)
  {
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
      {
        pcl::PointXYZRGBNormal p;
        p.x = x0 + i * 0.005f, p.y = j * 0.005f, p.z = 1.f;
        p.normal_x = 0, p.normal_y = 0, p.normal_z = -1;
        c.push_back(p);
      }
  };
  blob(0.f, 10);   // 100 points
  blob(0.5f, 12);  // 144 points
  blob(1.0f, 3);   // 9 points
  tabletop::ClusterParams p;
  p.min_cluster_size = 20;
  const auto cl = tabletop::clusterObjects(c, {}, p);
  ASSERT_EQ(cl.size(), 2u);
  EXPECT_EQ(cl[0].size(), 144u);  // largest first
  EXPECT_EQ(cl[1].size(), 100u);
  p.max_cluster_size = 120;
  EXPECT_EQ(tabletop::clusterObjects(c, {}, p).size(), 1u);
}

// The clusters stage asks CellBuckets about its own points through the cells' linked neighbours:
// the same points in the same order as the hash-table query (the refinement's breadth-first growth
// depends on that order), for clustered and scattered points, NaNs and a rebuild with another edge;
// without linkNeighbours() after a build it refuses.
TEST(CellBuckets, LinkedNeighboursEqualTheHashQuery)
{
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-0.1f, 0.1f);
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 3000; ++i) pts.emplace_back(u(rng), u(rng), i % 3 == 0 ? 1.f + 0.01f * u(rng) : 1.f + u(rng));
  pts[17] = Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
  tabletop::detail::CellBuckets b;
  for (double edge : {0.02, 0.007})
  {
    b.build(pts.size(), edge, [&](std::size_t i) { return pts[i]; });
    EXPECT_THROW(b.forNeighboursOf(0, [](int) {}), std::logic_error);
    b.linkNeighbours();
    std::size_t visits = 0;
    for (std::size_t i = 0; i < pts.size(); ++i)
    {
      std::vector<int> by_hash, by_link;
      b.forNeighbourCells(pts[i], [&](int j) { by_hash.push_back(j); });
      b.forNeighboursOf(i, [&](int j) { by_link.push_back(j); });
      ASSERT_EQ(by_hash, by_link) << "point " << i << ", edge " << edge;
      visits += by_link.size();
    }
    EXPECT_GT(visits, 3 * pts.size()) << "the points have neighbours";
  }
}

// Buckets kept as a thread's scratch grow with cells, not points: after one build of scattered
// points (a cell each) they are kept while that build is one of the last kScratchWindow, then
// start again empty, and the heap in use returns to what it was; the queries stay right.
TEST(CellBuckets, ScatteredBuildLeavesNoTablesBehind)
{
  std::vector<Eigen::Vector3f> ordinary, scattered;
  for (int i = 0; i < 100000; ++i)
  {
    ordinary.emplace_back(0.001f * float(i % 1000), 0.001f * float(i / 1000), 1.f);  // 100 points a cell
    scattered.emplace_back(0.05f * float(i % 1000), 0.05f * float(i / 1000), 1.f);   // a cell each
  }
  auto in_use_kb = []
  {
    const struct mallinfo2 m = mallinfo2();
    return long((m.uordblks + m.hblkhd) / 1024);  // heap and mmapped blocks
  };
  tabletop::detail::CellBuckets b;
  auto build = [&](const std::vector<Eigen::Vector3f>& pts)
  {
    b.build(pts.size(), 0.01, [&](std::size_t i) { return pts[i]; });
    b.linkNeighbours();
    return b.numCells();
  };
  for (std::size_t k = 0; k < tabletop::detail::kScratchWindow; ++k) ASSERT_EQ(build(ordinary), 1000u);
  const long before_kb = in_use_kb();
  ASSERT_EQ(build(scattered), scattered.size());
  const long after_scattered_kb = in_use_kb();
  EXPECT_GT(after_scattered_kb - before_kb, 2 * 1024) << "kB kept for the next builds (the test's premise)";
  for (std::size_t k = 0; k <= tabletop::detail::kScratchWindow; ++k) ASSERT_EQ(build(ordinary), 1000u);
  EXPECT_LT(in_use_kb() - before_kb, 512)
      << "kB still in use, " << after_scattered_kb - before_kb << " kB just after the scattered build";
  std::size_t neighbours = 0;
  b.forNeighboursOf(0, [&](int) { ++neighbours; });
  EXPECT_EQ(neighbours, 400u) << "the first point's cell and its 3 neighbours, 100 points each";
}

TEST(TablePlane, UpsideDownCameraIsHandledByTheAutoAxis)
{
  // The same scene stored with y up (camera rotated 180 degrees about its optical x axis, as some
  // PCD files are): the prior camera -y now points into the table, the opposite cone finds it.
  auto scene = tabletop_test::render(tabletop_test::tableFrame(40.f), {{0.f, 0.f, 0.1f, 0.1f, 0.15f}}, 0.002f);
  for (auto& p : scene.cloud) p.y = -p.y, p.z = -p.z;
  const Eigen::Vector3f up(scene.up.x(), -scene.up.y(), -scene.up.z());
  tabletop::VoxelGridResult<pcl::PointXYZRGB> v;
  tabletop::voxelGrid(scene.cloud, tabletop::VoxelGridParams(), v);
  CloudN n;
  tabletop::estimateNormals(v.cloud, tabletop::NormalParams(), n);
  const tabletop::TablePlane t = tabletop::segmentTablePlane(n, tabletop::PlaneParams());
  ASSERT_TRUE(t.found) << t.reason;
  EXPECT_EQ(t.axis_source, "estimated");
  EXPECT_LT(angleDeg(t.coefficients.head<3>(), up), 1.0);
  EXPECT_GT(t.coefficients.head<3>().dot(up), 0.f);
}

// The 2D hull (table outline, object footprints) against gift wrapping written here, on sets with
// and without the interior-point pre-filter (>= 64 points), collinear edges and duplicates.
namespace hull_check
{
float cross(const Eigen::Vector2f& o, const Eigen::Vector2f& a, const Eigen::Vector2f& b)
{
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

// Jarvis march: strict hull vertices (collinear points on an edge are skipped), counter-clockwise.
std::vector<Eigen::Vector2f> giftWrap(const std::vector<Eigen::Vector2f>& pts)
{
  std::size_t start = 0;
  for (std::size_t i = 1; i < pts.size(); ++i)
    if (pts[i].x() < pts[start].x() || (pts[i].x() == pts[start].x() && pts[i].y() < pts[start].y())) start = i;
  std::vector<Eigen::Vector2f> hull;
  Eigen::Vector2f cur = pts[start];
  do
  {
    hull.push_back(cur);
    Eigen::Vector2f next = pts[0] == cur ? pts[1 % pts.size()] : pts[0];
    for (const auto& p : pts)
    {
      if (p == cur) continue;
      const float c = cross(cur, next, p);
      if (c < 0 || (c == 0 && (p - cur).squaredNorm() > (next - cur).squaredNorm())) next = p;
    }
    cur = next;
  } while (cur != hull.front() && hull.size() <= pts.size());
  return hull;
}
}  // namespace hull_check

TEST(ConvexHull2d, EqualsGiftWrapping)
{
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  for (int trial = 0; trial < 60; ++trial)
  {
    const int n = trial < 20 ? 5 + trial * 3 : 100 + trial * 97;
    std::vector<Eigen::Vector2f> pts;
    for (int i = 0; i < n; ++i)
    {
      Eigen::Vector2f p(u(rng), u(rng));
      if (trial % 3 == 1 && p.norm() > 1.f) continue;  // a disk: many hull vertices
      if (trial % 3 == 2)
        p = Eigen::Vector2f(std::round(p.x() * 8.f) / 8.f,
                            std::round(p.y() * 4.f) / 4.f);  // a lattice: collinear + duplicates
      pts.push_back(p);
    }
    const auto expected = hull_check::giftWrap(pts);
    const auto got = tabletop::detail::convexHull2d(pts);
    ASSERT_EQ(got.size(), expected.size()) << "trial " << trial << ", " << pts.size() << " points";
    // Same vertices in the same cyclic counter-clockwise order.
    const auto first = std::find(got.begin(), got.end(), expected.front());
    ASSERT_NE(first, got.end()) << "trial " << trial;
    const std::size_t off = static_cast<std::size_t>(first - got.begin());
    for (std::size_t i = 0; i < expected.size(); ++i)
      ASSERT_EQ(got[(off + i) % got.size()], expected[i]) << "trial " << trial << " vertex " << i;
  }
}

// The RANSAC inlier test without acos for most points gives the very answer of the straight
// definition: on random normals and distances, and on angles within 1e-4 rad of the decision boundary.
TEST(TablePlane, FastInlierTestEqualsTheDefinition)
{
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> unit(0.f, 1.f);
  std::size_t checked = 0, inliers = 0;
  for (float w : {0.01f, 0.05f, 0.1f, 0.3f, 1.0f, 0.001f, 0.0f})
    for (float thr : {0.005f, 0.01f, 0.02f, 0.05f})
      for (int k = 0; k < 60000; ++k)
      {
        const float d = unit(rng) * thr * 1.2f;
        float c;
        if (k % 2 == 0)
          c = 1.f - 0.2f * unit(rng) * unit(rng);  // mostly near-parallel normals
        else
        {
          // right at the boundary: the angle that makes w * angle + (1 - w) d == thr, +-1e-4 rad
          const float a = w > 0.f ? (thr - (1.f - w) * d) / w : 0.f;
          c = std::cos(std::max(0.f, a + (unit(rng) - 0.5f) * 2e-4f));
        }
        const bool exact = tabletop::detail::normalPlaneInlierExact(c, d, w, thr);
        ASSERT_EQ(tabletop::detail::normalPlaneInlier(c, d, w, thr), exact)
            << "c " << c << " d " << d << " w " << w << " thr " << thr;
        ++checked;
        inliers += exact;
      }
  EXPECT_GT(inliers, checked / 10);  // both answers occur often
  EXPECT_LT(inliers, checked - checked / 10);
}

// computeObjects gathers every object in one sweep and skips runs of unlabelled points eight at a
// time: each object must still get exactly its finite points, in increasing order, with the mean
// and colour of those points, wherever its points fall relative to the blocks of eight (first and
// last point of the cloud, lone points, a size that is not a multiple of 8, labels out of range).
TEST(Objects, EachObjectGetsExactlyItsFinitePointsInOrder)
{
  std::mt19937 rng(7);
  for (const std::size_t n : {std::size_t(1), std::size_t(7), std::size_t(8), std::size_t(9), std::size_t(61),
                              std::size_t(1003), std::size_t(20000)})
  {
    pcl::PointCloud<pcl::PointXYZRGB> cloud;
    cloud.resize(n);
    std::vector<uint32_t> labels(n, 0u);
    const uint32_t num = 3;
    std::uniform_real_distribution<float> coord(-1.f, 1.f);
    std::uniform_int_distribution<int> pick(0, 99), colour(0, 255);
    for (std::size_t i = 0; i < n; ++i)
    {
      auto& p = cloud[i];
      p.x = coord(rng), p.y = coord(rng), p.z = 0.05f + 0.5f * (coord(rng) + 1.f);
      p.r = static_cast<uint8_t>(colour(rng)), p.g = static_cast<uint8_t>(colour(rng)),
      p.b = static_cast<uint8_t>(colour(rng));
      const int k = pick(rng);
      // mostly unlabelled, some runs, lone points, a label beyond num_labels, NaN points inside objects
      labels[i] = k < 80 ? 0u : k < 92 ? 1u : k < 96 ? 2u : k < 98 ? 3u : 7u;
      if (pick(rng) < 3) p.x = std::numeric_limits<float>::quiet_NaN();
    }
    labels[0] = 2;
    labels[n - 1] = 3;
    tabletop::TablePlane plane;
    plane.found = true;
    plane.coefficients = Eigen::Vector4f(0, 0, 1, 0);
    const auto objects = tabletop::computeObjects(cloud, labels, num, plane, tabletop::TableHull());
    ASSERT_EQ(objects.size(), num) << n;
    for (uint32_t k = 1; k <= num; ++k)
    {
      std::vector<int> expected;
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      double r = 0;
      float zmax = -1e9f;
      for (std::size_t i = 0; i < n; ++i)
        if (labels[i] == k && std::isfinite(cloud[i].x))
        {
          expected.push_back(static_cast<int>(i));
          sum += cloud[i].getVector3fMap().cast<double>();
          r += cloud[i].r;
          zmax = std::max(zmax, cloud[i].z);
        }
      const tabletop::ObjectInfo& o = objects[k - 1];
      EXPECT_EQ(o.label, k);
      EXPECT_EQ(o.indices, expected) << "n " << n << " label " << k;
      EXPECT_EQ(o.point_count, expected.size());
      if (expected.empty()) continue;
      const Eigen::Vector3f mean = (sum / double(expected.size())).cast<float>();
      EXPECT_NEAR((o.centroid - mean).norm(), 0.f, 1e-6f) << n << " " << k;
      EXPECT_EQ(o.r, static_cast<uint8_t>(std::lround(r / double(expected.size()))));
      EXPECT_NEAR(o.aabb_max.z(), zmax, 1e-5f);  // table frame z = height above z = 0
    }
  }
}

// A thread's scratch is kept across frames while the stream's frames are of one size (within a
// factor of two), and dropped once none of the last kScratchWindow frames needed half of what a rare
// large frame left it sized for (else the heap in use of a manager grows with every such frame that
// meets a new thread); a small scratch is never dropped.
TEST(ThreadScratch, KeptForASteadyStreamDroppedAfterARareLargeFrame)
{
  using tabletop::detail::kScratchWindow;
  struct Tag;
  auto scratch = [](std::size_t n) -> std::vector<int>&
  {
    std::vector<int>& s = tabletop::detail::threadScratch<std::vector<int>, Tag>(n);
    if (s.size() < n) s.resize(n);
    return s;
  };
  auto capacity = [](std::size_t n) { return tabletop::detail::threadScratch<std::vector<int>, Tag>(n).capacity(); };
  const std::size_t vga = 640 * 480;
  const int* kept = scratch(vga).data();
  for (std::size_t frame = 0; frame < 3 * kScratchWindow; ++frame)
    ASSERT_EQ(scratch(vga / 2 + frame).data(), kept) << "frame " << frame;
  // A 1280x960 frame, then 640x480 ones: the large scratch stays while the large frame is one of
  // the last kScratchWindow, and goes before the next.
  EXPECT_GE(scratch(4 * vga).capacity(), 4 * vga);
  for (std::size_t frame = 1; frame < kScratchWindow; ++frame)
    ASSERT_GE(capacity(vga), 4 * vga) << "frame " << frame << " after the large one";
  EXPECT_EQ(capacity(vga), 0u);
  kept = scratch(vga).data();
  for (std::size_t frame = 0; frame < 3 * kScratchWindow; ++frame)
    ASSERT_EQ(scratch(vga).data(), kept) << "frame " << frame << " after the drop";
  // Another thread has its own.
  std::thread([&] { EXPECT_EQ(capacity(vga), 0u); }).join();
  // Sized for kScratchFloor elements or fewer: kept whatever comes after.
  struct SmallTag;
  auto small = [](std::size_t n) -> std::vector<int>&
  {
    std::vector<int>& s = tabletop::detail::threadScratch<std::vector<int>, SmallTag>(n);
    if (s.size() < n) s.resize(n);
    return s;
  };
  const int* small_kept = small(tabletop::detail::kScratchFloor).data();
  for (std::size_t frame = 0; frame < 3 * kScratchWindow; ++frame) ASSERT_EQ(small(10).data(), small_kept);
}

// A frame whose points mostly fall in voxels of their own leaves no tables sized for it behind once
// the stream's frames no longer need them: the heap in use returns to what it was. 150,000 voxels,
// as the 640x480 clouds with random coordinates of the long fuzz run gave.
TEST(VoxelGrid, ScatteredFrameLeavesNoTablesBehind)
{
  auto grid = [](int points, float spacing_x, float spacing_y)
  {
    pcl::PointCloud<pcl::PointXYZRGB> c;
    for (int i = 0; i < points; ++i)
    {
      pcl::PointXYZRGB p;
      p.x = spacing_x * (float(i % 1000) + 0.5f);  // (+ 0.5: clear of the voxels' edges)
      p.y = spacing_y * (float(i / 1000) + 0.5f);
      p.z = 1.0f;
      c.push_back(p);
    }
    return c;
  };
  const auto ordinary = grid(300000, 0.001f, 0.01f);  // 10 points a voxel (along x): 30,000 voxels
  const auto scattered = grid(150000, 0.02f, 0.02f);  // a voxel per point
  tabletop::VoxelGridParams params;
  params.num_threads = 2;
  auto in_use_kb = []
  {
    const struct mallinfo2 m = mallinfo2();
    return long((m.uordblks + m.hblkhd) / 1024);  // heap and mmapped blocks
  };
  auto run = [&](const pcl::PointCloud<pcl::PointXYZRGB>& c)
  {
    tabletop::VoxelGridResult<pcl::PointXYZRGB> r;
    tabletop::voxelGrid(c, params, r);
    return r.cloud.size();
  };
  for (std::size_t k = 0; k < tabletop::detail::kScratchWindow; ++k) ASSERT_EQ(run(ordinary), 30000u);
  const long before_kb = in_use_kb();
  ASSERT_EQ(run(scattered), scattered.size());
  const long after_scattered_kb = in_use_kb();
  EXPECT_GT(after_scattered_kb - before_kb, 4 * 1024) << "kB kept for the next frames (the test's premise)";
  for (std::size_t k = 0; k < tabletop::detail::kScratchWindow; ++k) ASSERT_EQ(run(ordinary), 30000u);
  EXPECT_LT(in_use_kb() - before_kb, 2 * 1024)
      << "kB still in use, " << after_scattered_kb - before_kb << " kB just after the scattered frame";
}
