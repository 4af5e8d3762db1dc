/**
 * \file test_scene_generator.cpp
 * \brief Unit tests of the synthetic tabletop scene generator (world, cameras, renderer, PCD/JSON output).
 */
#include <gtest/gtest.h>
#include <pcl/io/pcd_io.h>
#include <unistd.h>

#include <algorithm>
#include <boost/property_tree/json_parser.hpp>
#include <boost/property_tree/ptree.hpp>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "scene/scene_generator.h"

namespace ts = tabletop::scene;

namespace
{

bool sameBits(float a, float b)
{
  return std::memcmp(&a, &b, sizeof(float)) == 0 || (std::isnan(a) && std::isnan(b));
}

/// Number of points that differ in xyz (bitwise, NaN == NaN), color or label.
size_t countDifferences(const pcl::PointCloud<pcl::PointXYZRGBL>& a, const pcl::PointCloud<pcl::PointXYZRGBL>& b)
{
  if (a.size() != b.size()) return std::max(a.size(), b.size());
  size_t diff = 0;
  for (size_t i = 0; i < a.size(); ++i)
  {
    const auto &p = a[i], &q = b[i];
    if (!sameBits(p.x, q.x) || !sameBits(p.y, q.y) || !sameBits(p.z, q.z) || p.rgba != q.rgba || p.label != q.label)
      ++diff;
  }
  return diff;
}

ts::RenderSpec exact()
{
  ts::RenderSpec r;
  r.noise = false;
  r.nan_holes = false;
  return r;
}

double angleFromCameraUpDeg(const Eigen::Vector4f& plane)
{
  return std::acos(std::clamp(-plane.y(), -1.f, 1.f)) * 180.0 / M_PI;  // angle between normal and (0,-1,0)
}

/// True when p (base frame) is inside the object shrunk by margin (negative margin: grown).
bool insideObject(const ts::Object& o, const Eigen::Vector3f& p_base, float margin)
{
  const Eigen::Vector3f p = o.pose.inverse(Eigen::Isometry) * p_base;
  if (o.shape == "cylinder")
  {
    const float r = 0.5f * o.dimensions.x() - margin;
    return r > 0.f && p.x() * p.x() + p.y() * p.y() <= r * r && std::fabs(p.z()) <= 0.5f * o.dimensions.z() - margin;
  }
  for (int i = 0; i < 3; ++i)
    if (std::fabs(p[i]) > 0.5f * o.dimensions[i] - margin) return false;
  return true;
}

/// Distance (meters) from p (base frame) to the object's surface, for points outside or inside.
float surfaceDistance(const ts::Object& o, const Eigen::Vector3f& p_base)
{
  const Eigen::Vector3f p = o.pose.inverse(Eigen::Isometry) * p_base;
  const Eigen::Vector3f h = 0.5f * o.dimensions;
  if (o.shape == "cylinder")
  {
    const float radial = std::hypot(p.x(), p.y()) - h.x();
    const float axial = std::fabs(p.z()) - h.z();
    if (radial <= 0.f && axial <= 0.f) return std::min(-radial, -axial);
    return std::hypot(std::max(radial, 0.f), std::max(axial, 0.f));
  }
  const Eigen::Vector3f q = p.cwiseAbs() - h;
  if ((q.array() <= 0.f).all()) return -q.maxCoeff();
  return q.cwiseMax(0.f).norm();
}

/// Points on the object's surface, about step apart (base frame).
std::vector<Eigen::Vector3f> surfaceSamples(const ts::Object& o, float step)
{
  std::vector<Eigen::Vector3f> out;
  const Eigen::Vector3f h = 0.5f * o.dimensions;
  auto n = [step](float len) { return std::max(2, static_cast<int>(std::ceil(len / step)) + 1); };
  if (o.shape == "cylinder")
  {
    const int na = n(2.f * static_cast<float>(M_PI) * h.x()), nz = n(2.f * h.z()), nr = n(h.x());
    for (int i = 0; i < na; ++i)
    {
      const float a = 2.f * static_cast<float>(M_PI) * i / na;
      for (int k = 0; k < nz; ++k)
        out.push_back(o.pose *
                      Eigen::Vector3f(h.x() * std::cos(a), h.x() * std::sin(a), -h.z() + 2.f * h.z() * k / (nz - 1)));
      for (int k = 0; k < nr; ++k)
        for (float z : {-h.z(), h.z()})
        {
          const float r = h.x() * k / (nr - 1);
          out.push_back(o.pose * Eigen::Vector3f(r * std::cos(a), r * std::sin(a), z));
        }
    }
    return out;
  }
  for (int axis = 0; axis < 3; ++axis)
  {
    const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
    const int n1 = n(2.f * h[a1]), n2 = n(2.f * h[a2]);
    for (float s : {-1.f, 1.f})
      for (int i = 0; i < n1; ++i)
        for (int j = 0; j < n2; ++j)
        {
          Eigen::Vector3f p;
          p[axis] = s * h[axis];
          p[a1] = -h[a1] + 2.f * h[a1] * i / (n1 - 1);
          p[a2] = -h[a2] + 2.f * h[a2] * j / (n2 - 1);
          out.push_back(o.pose * p);
        }
  }
  return out;
}

std::string tempPath(const std::string& name)
{
  return (testing::TempDir().empty() ? std::string("/tmp/") : testing::TempDir()) + "scene_gen_" +
         std::to_string(::getpid()) + "_" + name;
}

}  // namespace

// ------------------------------------------------------------------------------------------ determinism

TEST(SceneGenerator, SameSeedGivesIdenticalScene)
{
  const ts::Scene a = ts::generateScene(7);
  const ts::Scene b = ts::generateScene(7);
  EXPECT_EQ(countDifferences(a.cloud, b.cloud), 0u);
  ASSERT_EQ(a.world.objects.size(), b.world.objects.size());
  for (size_t i = 0; i < a.world.objects.size(); ++i)
  {
    EXPECT_TRUE(a.world.objects[i].pose.isApprox(b.world.objects[i].pose, 0.f));
    EXPECT_EQ(a.world.objects[i].dimensions, b.world.objects[i].dimensions);
  }
  EXPECT_EQ(a.visible_points, b.visible_points);
  EXPECT_TRUE(a.camera.pose_in_base.isApprox(b.camera.pose_in_base, 0.f));
}

TEST(SceneGenerator, DifferentSeedGivesDifferentScene)
{
  const ts::Scene a = ts::generateScene(7);
  const ts::Scene b = ts::generateScene(8);
  EXPECT_GT(countDifferences(a.cloud, b.cloud), a.cloud.size() / 2);
  EXPECT_NE(a.world.table_size, b.world.table_size);
  // Only the render seed changes: same geometry, different noise.
  ts::RenderSpec r1, r2;
  r1.seed = 1;
  r2.seed = 2;
  const ts::Scene c = ts::render(a.world, a.camera, r1);
  const ts::Scene d = ts::render(a.world, a.camera, r2);
  size_t valid = 0;
  for (const auto& p : c.cloud) valid += std::isfinite(p.z);
  EXPECT_GT(countDifferences(c.cloud, d.cloud), 9 * valid / 10);  // every valid point has its own noise
}

// ------------------------------------------------------------------------------------------ world

TEST(SceneGenerator, WorldRespectsRanges)
{
  for (uint32_t seed = 0; seed < 60; ++seed)
  {
    ts::WorldSpec spec;
    spec.seed = seed;
    const ts::World w = ts::generateWorld(spec);
    SCOPED_TRACE("seed " + std::to_string(seed));
    EXPECT_GE(w.table_size.x(), 0.8f);
    EXPECT_LE(w.table_size.x(), 1.6f);
    EXPECT_GE(w.table_size.y(), 0.6f);
    EXPECT_LE(w.table_size.y(), 1.0f);
    EXPECT_GE(w.table_height, 0.6f);
    EXPECT_LE(w.table_height, 0.9f);
    EXPECT_FLOAT_EQ(w.table_pose.translation().z(), w.table_height);
    EXPECT_GT(w.table_pose.linear().col(2).z(), 0.9999f);  // table frame z is base z
    ASSERT_GE(w.objects.size(), 3u);
    ASSERT_LE(w.objects.size(), 7u);
    for (size_t i = 0; i < w.objects.size(); ++i)
    {
      const ts::Object& o = w.objects[i];
      EXPECT_EQ(o.label, 20u + 10u * i);
      ASSERT_TRUE(o.shape == "box" || o.shape == "cylinder") << o.shape;
      for (int k = 0; k < 3; ++k)
      {
        EXPECT_GE(o.dimensions[k], 0.04f - 1e-6f);
        EXPECT_LE(o.dimensions[k], 0.25f + 1e-6f);
      }
      if (o.shape == "cylinder")
      {
        EXPECT_EQ(o.dimensions.x(), o.dimensions.y());
      }
      // Upright, on the table's top, inside its rectangle.
      EXPECT_GT(o.pose.linear().col(2).z(), 0.9999f);
      const Eigen::Vector3f in_table = w.table_pose.inverse(Eigen::Isometry) * o.pose.translation();
      EXPECT_LT(std::fabs(in_table.x()), 0.5f * w.table_size.x());
      EXPECT_LT(std::fabs(in_table.y()), 0.5f * w.table_size.y());
      if (!o.stacked)
      {
        EXPECT_NEAR(in_table.z(), 0.5f * o.dimensions.z(), 1e-5f);
      }
    }
  }
}

TEST(SceneGenerator, ObjectCountFollowsSpec)
{
  ts::WorldSpec spec;
  spec.min_objects = spec.max_objects = 12;
  for (uint32_t seed = 0; seed < 10; ++seed)
  {
    spec.seed = seed;
    EXPECT_EQ(ts::generateWorld(spec).objects.size(), 12u);
  }
  spec.min_objects = spec.max_objects = 0;
  const ts::World empty = ts::generateWorld(spec);
  EXPECT_TRUE(empty.objects.empty());
  const ts::Scene s = ts::render(empty, ts::defaultCamera(empty, 1), exact());
  EXPECT_GT(s.table_points, 50000);
  for (const auto& p : s.cloud) EXPECT_TRUE(p.label == ts::kTableLabel || p.label == ts::kInvalidLabel);
}

TEST(SceneGenerator, ColorsAreDistinctAndSaturated)
{
  for (uint32_t seed = 0; seed < 40; ++seed)
  {
    ts::WorldSpec spec;
    spec.seed = seed;
    const ts::World w = ts::generateWorld(spec);
    auto sat = [](int r, int g, int b)
    {
      const int mx = std::max({r, g, b}), mn = std::min({r, g, b});
      return mx > 0 ? double(mx - mn) / mx : 0.0;
    };
    EXPECT_LT(sat(w.table_r, w.table_g, w.table_b), 0.25);
    for (size_t i = 0; i < w.objects.size(); ++i)
    {
      const auto& a = w.objects[i];
      EXPECT_GE(sat(a.r, a.g, a.b), 0.7) << "seed " << seed << " object " << a.label;
      for (size_t j = i + 1; j < w.objects.size(); ++j)
      {
        const auto& b = w.objects[j];
        const int d = std::abs(a.r - b.r) + std::abs(a.g - b.g) + std::abs(a.b - b.b);
        EXPECT_GT(d, 60) << "seed " << seed << ": colors of " << a.label << " and " << b.label;
      }
    }
  }
}

TEST(SceneGenerator, NoInterpenetrationTouchingMeansContact)
{
  int touching_pairs = 0, stacked = 0;
  for (uint32_t seed = 0; seed < 40; ++seed)
  {
    ts::WorldSpec spec;
    spec.seed = seed;
    const ts::World w = ts::generateWorld(spec);
    for (size_t i = 0; i < w.objects.size(); ++i)
      for (size_t j = 0; j < w.objects.size(); ++j)
      {
        if (i == j) continue;
        const ts::Object &a = w.objects[i], &b = w.objects[j];
        const bool touch = std::count(a.touching_labels.begin(), a.touching_labels.end(), b.label) > 0;
        const bool stack = (a.stacked && a.supported_by == b.label) || (b.stacked && b.supported_by == a.label);
        // Touching is symmetric.
        EXPECT_EQ(touch, std::count(b.touching_labels.begin(), b.touching_labels.end(), a.label) > 0);
        if (touch && i < j) ++touching_pairs;
        bool penetrates = false, within_3mm = false, within_2cm = false;
        for (const auto& p : surfaceSamples(a, 0.004f))
        {
          penetrates |= insideObject(b, p, 0.001f);
          within_3mm |= insideObject(b, p, -0.003f);
          within_2cm |= insideObject(b, p, -0.02f);
        }
        SCOPED_TRACE("seed " + std::to_string(seed) + " objects " + std::to_string(a.label) + ", " +
                     std::to_string(b.label));
        EXPECT_FALSE(penetrates);
        if (touch || stack)
          EXPECT_TRUE(within_3mm);  // in contact
        else
          EXPECT_FALSE(within_2cm);  // clearly apart (clearance 3 cm)
      }
    for (const auto& o : w.objects) stacked += o.stacked;
  }
  EXPECT_GT(touching_pairs, 5);
  EXPECT_GT(stacked, 3);
}

TEST(SceneGenerator, StackedObjectStandsOnAnotherObjectsTop)
{
  int checked = 0;
  for (uint32_t seed = 0; seed < 60; ++seed)
  {
    ts::WorldSpec spec;
    spec.seed = seed;
    const ts::World w = ts::generateWorld(spec);
    for (const auto& o : w.objects)
    {
      if (!o.stacked)
      {
        EXPECT_EQ(o.supported_by, 0u);
        continue;
      }
      ASSERT_GE(o.supported_by, 20u);
      const size_t k = (o.supported_by - 20u) / 10u;
      ASSERT_LT(k, w.objects.size());
      const ts::Object& below = w.objects[k];
      EXPECT_FALSE(below.stacked);  // one level
      EXPECT_EQ(o.shape, "box");
      EXPECT_EQ(below.shape, "box");
      const float bottom = ts::topAboveTable(w, o) - o.dimensions.z();
      EXPECT_NEAR(bottom, ts::topAboveTable(w, below), 1e-5f) << "seed " << seed << " object " << o.label;
      // Its bottom face lies on the top face of the object below: every bottom corner is on it.
      for (float sx : {-0.5f, 0.5f})
        for (float sy : {-0.5f, 0.5f})
        {
          const Eigen::Vector3f corner =
              o.pose * Eigen::Vector3f(sx * o.dimensions.x(), sy * o.dimensions.y(), -0.5f * o.dimensions.z());
          const Eigen::Vector3f local = below.pose.inverse(Eigen::Isometry) * corner;
          EXPECT_LE(std::fabs(local.x()), 0.5f * below.dimensions.x() + 1e-4f);
          EXPECT_LE(std::fabs(local.y()), 0.5f * below.dimensions.y() + 1e-4f);
          EXPECT_NEAR(local.z(), 0.5f * below.dimensions.z(), 1e-4f);
        }
      ++checked;
    }
  }
  EXPECT_GT(checked, 3);
}

TEST(SceneGenerator, FlagsDisableStackingAndTouching)
{
  for (uint32_t seed = 0; seed < 30; ++seed)
  {
    ts::WorldSpec spec;
    spec.seed = seed;
    spec.allow_stacked = false;
    spec.allow_touching = false;
    for (const auto& o : ts::generateWorld(spec).objects)
    {
      EXPECT_FALSE(o.stacked);
      EXPECT_FALSE(o.touching);
      EXPECT_TRUE(o.touching_labels.empty());
    }
  }
}

TEST(SceneGenerator, InvalidSpecsAreRejected)
{
  ts::WorldSpec spec;
  spec.min_objects = 5;
  spec.max_objects = 4;
  EXPECT_THROW(ts::generateWorld(spec), std::invalid_argument);
  spec.min_objects = -1;
  EXPECT_THROW(ts::generateWorld(spec), std::invalid_argument);
  spec = ts::WorldSpec();
  spec.max_objects = ts::kMaxObjects + 1;
  EXPECT_THROW(ts::generateWorld(spec), std::invalid_argument);
  spec = ts::WorldSpec();
  spec.clearance = 0.0;
  EXPECT_THROW(ts::generateWorld(spec), std::invalid_argument);

  const ts::World w = ts::generateWorld(ts::WorldSpec());
  ts::Camera cam = ts::defaultCamera(w, 0);
  cam.width = 0;
  EXPECT_THROW(ts::render(w, cam, ts::RenderSpec()), std::invalid_argument);
  cam = ts::defaultCamera(w, 0);
  cam.fx = -1;
  EXPECT_THROW(ts::render(w, cam, ts::RenderSpec()), std::invalid_argument);
  EXPECT_TRUE(ts::viewpointsAround(w, 0, 1).empty());
  EXPECT_TRUE(ts::viewpointsAround(w, -3, 1).empty());
  EXPECT_THROW(ts::viewpointsAround(w, ts::kMaxViewpoints + 1, 1), std::invalid_argument);
}

// ------------------------------------------------------------------------------------------ cameras

TEST(SceneGenerator, TableNormalIs30To50DegreesFromCameraUp)
{
  for (uint32_t seed = 0; seed < 40; ++seed)
  {
    const ts::World w = ts::generateWorld(ts::WorldSpec{seed});
    const ts::Camera cam = ts::defaultCamera(w, seed);
    const Eigen::Vector4f plane = ts::tablePlaneInCamera(w, cam);
    EXPECT_NEAR(plane.head<3>().norm(), 1.f, 1e-5f);
    const double angle = angleFromCameraUpDeg(plane);
    EXPECT_GE(angle, 30.0) << "seed " << seed;
    EXPECT_LE(angle, 50.0) << "seed " << seed;
    // The camera is above the table (d > 0 with the normal up), 0.35 .. 0.93 m above it.
    EXPECT_GT(plane.w(), 0.35f);
    EXPECT_LT(plane.w(), 0.93f);
    for (const auto& v : ts::viewpointsAround(w, 5, seed))
    {
      const double a = angleFromCameraUpDeg(ts::tablePlaneInCamera(w, v));
      EXPECT_GE(a, 30.0);
      EXPECT_LE(a, 50.0);
    }
  }
}

TEST(SceneGenerator, MostObjectsInViewSomePartlyOut)
{
  int objects = 0, visible = 0, cut_by_border = 0;
  for (uint32_t seed = 0; seed < 30; ++seed)
  {
    const ts::Scene s = ts::generateScene(seed);
    std::set<uint32_t> at_border;
    const int w = static_cast<int>(s.cloud.width), h = static_cast<int>(s.cloud.height);
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u)
        if (u == 0 || v == 0 || u == w - 1 || v == h - 1)
          if (s.cloud.at(u, v).label >= 20) at_border.insert(s.cloud.at(u, v).label);
    cut_by_border += static_cast<int>(at_border.size());
    int seen = 0;
    for (int n : s.visible_points) seen += n > 100;
    objects += static_cast<int>(s.visible_points.size());
    visible += seen;
    EXPECT_GE(2 * seen, static_cast<int>(s.visible_points.size())) << "seed " << seed;
  }
  EXPECT_GE(visible, 0.8 * objects);
  EXPECT_GT(cut_by_border, 0);
}

// ------------------------------------------------------------------------------------------ rendering

TEST(SceneGenerator, CloudIsOrganized640x480)
{
  const ts::Scene s = ts::generateScene(3);
  EXPECT_EQ(s.cloud.width, 640u);
  EXPECT_EQ(s.cloud.height, 480u);
  EXPECT_EQ(s.cloud.size(), 640u * 480u);
  EXPECT_TRUE(s.cloud.isOrganized());
  EXPECT_FALSE(s.cloud.is_dense);
  // A real scene's share of valid points (mOSD: 54-68 %).
  size_t valid = 0;
  for (const auto& p : s.cloud) valid += std::isfinite(p.z);
  EXPECT_GT(valid, s.cloud.size() / 3);
  EXPECT_LT(valid, s.cloud.size());
}

TEST(SceneGenerator, LabelsFollowConventionAndMatchVisiblePoints)
{
  for (uint32_t seed = 0; seed < 10; ++seed)
  {
    const ts::Scene s = ts::generateScene(seed);
    std::map<uint32_t, int> count;
    for (const auto& p : s.cloud)
    {
      ++count[p.label];
      const bool valid = std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z);
      EXPECT_EQ(valid, p.label != ts::kInvalidLabel);  // NaN <=> label 0
    }
    int table = 0;
    for (const auto& kv : count)
    {
      if (kv.first == ts::kInvalidLabel) continue;
      if (kv.first == ts::kTableLabel)
      {
        table = kv.second;
        continue;
      }
      ASSERT_GE(kv.first, 20u) << "label " << kv.first;
      ASSERT_EQ((kv.first - 20u) % 10u, 0u) << "label " << kv.first;
      const size_t i = (kv.first - 20u) / 10u;
      ASSERT_LT(i, s.world.objects.size()) << "label " << kv.first;
      EXPECT_EQ(s.visible_points[i], kv.second);
    }
    EXPECT_EQ(s.table_points, table);
    EXPECT_GT(table, 50000);
    ASSERT_EQ(s.visible_points.size(), s.world.objects.size());
    ASSERT_EQ(s.objects_camera.size(), s.world.objects.size());
    for (size_t i = 0; i < s.world.objects.size(); ++i)
      EXPECT_EQ(count.count(s.world.objects[i].label) ? count[s.world.objects[i].label] : 0, s.visible_points[i]);
  }
}

TEST(SceneGenerator, NoiseFreePointsLieOnTheirSurfaces)
{
  for (uint32_t seed = 0; seed < 6; ++seed)
  {
    const ts::World w = ts::generateWorld(ts::WorldSpec{seed});
    std::vector<ts::Camera> cams = ts::viewpointsAround(w, 3, seed);
    cams.push_back(ts::defaultCamera(w, seed));
    for (const auto& cam : cams)
    {
      const ts::Scene s = ts::render(w, cam, exact());
      const Eigen::Vector4f plane = s.table_plane_camera;
      float worst_table = 0.f, worst_object = 0.f;
      for (const auto& p : s.cloud)
      {
        if (p.label == ts::kInvalidLabel) continue;
        const Eigen::Vector3f pc = p.getVector3fMap();
        const Eigen::Vector3f pb = cam.pose_in_base * pc;
        if (p.label == ts::kTableLabel)
        {
          worst_table = std::max(worst_table, std::fabs(plane.head<3>().dot(pc) + plane.w()));
          const Eigen::Vector3f in_table = w.table_pose.inverse(Eigen::Isometry) * pb;
          EXPECT_LE(std::fabs(in_table.x()), 0.5f * w.table_size.x() + 1e-3f);
          EXPECT_LE(std::fabs(in_table.y()), 0.5f * w.table_size.y() + 1e-3f);
          EXPECT_NEAR(pb.z(), w.table_height, 1e-3f);
        }
        else
        {
          const ts::Object& o = w.objects[(p.label - 20u) / 10u];
          worst_object = std::max(worst_object, std::fabs(surfaceDistance(o, pb)));
          // The color is the object's own (no noise).
          EXPECT_EQ(p.r, o.r);
          EXPECT_EQ(p.g, o.g);
          EXPECT_EQ(p.b, o.b);
        }
      }
      EXPECT_LT(worst_table, 1e-3f);   // noise off: exactly on the reported plane within 1 mm
      EXPECT_LT(worst_object, 1e-3f);  // every object point on its own object's surface
      EXPECT_GT(s.table_points, 10000);
    }
  }
}

TEST(SceneGenerator, NearestSurfaceWinsAndMissesHitNothing)
{
  for (uint32_t seed = 0; seed < 5; ++seed)
  {
    const ts::World w = ts::generateWorld(ts::WorldSpec{seed});
    const ts::Camera cam = ts::defaultCamera(w, seed);
    const ts::Scene s = ts::render(w, cam, exact());
    std::vector<Eigen::Isometry3f> inv;
    for (const auto& o : w.objects)
      inv.push_back(o.pose.inverse(Eigen::Isometry) * cam.pose_in_base);  // camera -> object
    const Eigen::Isometry3f table_inv = w.table_pose.inverse(Eigen::Isometry) * cam.pose_in_base;
    auto blocked = [&](const Eigen::Vector3f& pc)
    {
      for (size_t k = 0; k < w.objects.size(); ++k)
      {
        const ts::Object& o = w.objects[k];
        const Eigen::Vector3f p = inv[k] * pc;
        const Eigen::Vector3f h = 0.5f * o.dimensions;
        const bool in = o.shape == "cylinder"
                            ? p.x() * p.x() + p.y() * p.y() <= h.x() * h.x() && std::fabs(p.z()) <= h.z()
                            : (p.cwiseAbs().array() <= h.array()).all();
        if (in) return true;
      }
      return false;
    };
    // Depth at which the ray crosses the table top inside its rectangle, or +inf.
    auto tableCrossing = [&](const Eigen::Vector3f& ray)
    {
      const Eigen::Vector3f o = table_inv.translation(), d = table_inv.linear() * ray;
      const float z = -o.z() / d.z();
      const Eigen::Vector3f q = o + z * d;
      return z > 0.f && std::fabs(q.x()) <= 0.5f * w.table_size.x() && std::fabs(q.y()) <= 0.5f * w.table_size.y()
                 ? z
                 : std::numeric_limits<float>::infinity();
    };
    int rays = 0;
    for (int v = 3; v < cam.height; v += 11)
      for (int u = 5; u < cam.width; u += 13)
      {
        const auto& p = s.cloud.at(u, v);
        const Eigen::Vector3f ray(static_cast<float>((u - cam.cx) / cam.fx), static_cast<float>((v - cam.cy) / cam.fy),
                                  1.f);
        // From the camera to 2 mm before the hit (or to 3 m for a miss) the ray is in free space.
        const float end = std::isfinite(p.z) ? p.z - 0.002f / ray.norm() : 3.f;
        bool hit = tableCrossing(ray) < end;
        for (float z = 0.05f; z < end && !hit; z += 0.004f) hit = blocked(z * ray);
        EXPECT_FALSE(hit) << "seed " << seed << " pixel " << u << "," << v << " label " << p.label;
        ++rays;
      }
    EXPECT_GT(rays, 1500);
  }
}

TEST(SceneGenerator, NoisyTablePointsFitPlaneWithinKinectNoise)
{
  const ts::Scene s = ts::generateScene(11);
  const Eigen::Vector4f plane = s.table_plane_camera;
  double sum2 = 0.0, worst = 0.0, raw2 = 0.0;
  int n = 0;
  for (const auto& p : s.cloud)
  {
    if (p.label != ts::kTableLabel) continue;
    const Eigen::Vector3f pc = p.getVector3fMap();
    const double r = plane.head<3>().dot(pc) + plane.w();
    // Noise is along the ray: a depth error e moves the point by e * (n . ray / ray_z) off the plane.
    const Eigen::Vector3f ray(pc.x() / pc.z(), pc.y() / pc.z(), 1.f);
    const double sigma_z = 0.0012 + 0.0019 * (pc.z() - 0.4) * (pc.z() - 0.4);
    const double normalized = r / (sigma_z * std::fabs(plane.head<3>().dot(ray)));
    sum2 += normalized * normalized;
    raw2 += r * r;
    worst = std::max(worst, std::fabs(normalized));
    ++n;
  }
  ASSERT_GT(n, 50000);
  const double rms = std::sqrt(sum2 / n);
  EXPECT_NEAR(rms, 1.0, 0.1);  // residuals are the documented sigma(z)
  EXPECT_LT(worst, 6.5);
  EXPECT_GT(std::sqrt(raw2 / n), 0.0003);  // there is noise
  EXPECT_LT(std::sqrt(raw2 / n), 0.004);
}

TEST(SceneGenerator, BoxSeenFromAboveHasItsHeight)
{
  int checked = 0;
  for (uint32_t seed = 0; seed < 20; ++seed)
  {
    const ts::World w = ts::generateWorld(ts::WorldSpec{seed});
    const ts::Camera cam = ts::defaultCamera(w, seed);
    const ts::Scene s = ts::render(w, cam, exact());
    const Eigen::Vector4f plane = s.table_plane_camera;
    for (size_t i = 0; i < w.objects.size(); ++i)
    {
      const ts::Object& o = w.objects[i];
      if (o.shape != "box") continue;
      // Seen from above: the pixel of the center of its top face shows this box.
      const Eigen::Vector3f top_center = o.pose * Eigen::Vector3f(0, 0, 0.5f * o.dimensions.z());
      Eigen::Vector2f px;
      if (!ts::projectToImage(cam, top_center, px)) continue;
      const int u = static_cast<int>(std::lround(px.x())), v = static_cast<int>(std::lround(px.y()));
      if (u < 0 || v < 0 || u >= cam.width || v >= cam.height || s.cloud.at(u, v).label != o.label) continue;
      float max_height = -1.f;
      for (const auto& p : s.cloud)
        if (p.label == o.label) max_height = std::max(max_height, plane.head<3>().dot(p.getVector3fMap()) + plane.w());
      const float expected = o.stacked ? ts::topAboveTable(w, o) : o.dimensions.z();
      EXPECT_NEAR(max_height, expected, 0.002f) << "seed " << seed << " box " << o.label;
      ++checked;
    }
  }
  EXPECT_GT(checked, 10);
}

TEST(SceneGenerator, HolesAreInvalidAndAddedOnlyWithTheFlag)
{
  const ts::World w = ts::generateWorld(ts::WorldSpec{5});
  const ts::Camera cam = ts::defaultCamera(w, 5);
  ts::RenderSpec holes = exact();
  holes.nan_holes = true;
  holes.seed = 9;
  const ts::Scene a = ts::render(w, cam, exact());
  const ts::Scene b = ts::render(w, cam, holes);
  size_t lost = 0, gained = 0;
  for (size_t i = 0; i < a.cloud.size(); ++i)
  {
    const bool va = std::isfinite(a.cloud[i].z), vb = std::isfinite(b.cloud[i].z);
    lost += va && !vb;
    gained += !va && vb;
    if (va && vb)
    {
      EXPECT_EQ(a.cloud[i].label, b.cloud[i].label);
    }
    if (!vb)
    {
      EXPECT_EQ(b.cloud[i].label, ts::kInvalidLabel);
    }
  }
  EXPECT_EQ(gained, 0u);
  EXPECT_GT(lost, 50u);     // a few blobs ...
  EXPECT_LT(lost, 20000u);  // ... not a big part of the image
}

// ------------------------------------------------------------------------------------------ output

TEST(SceneGenerator, PcdRoundTripKeepsPointsAndLabels)
{
  const ts::Scene s = ts::generateScene(21);
  const std::string path = tempPath("roundtrip.pcd");
  ts::writeScenePcd(s, path);
  {
    std::ifstream in(path, std::ios::binary);
    std::string line, fields, data;
    while (std::getline(in, line) && line.rfind("DATA", 0) != 0)
      if (line.rfind("FIELDS", 0) == 0) fields = line;
    data = line;
    EXPECT_EQ(data, "DATA binary_compressed");
    EXPECT_EQ(fields, "FIELDS x y z rgba label");
  }
  pcl::PointCloud<pcl::PointXYZRGBL> back;
  ASSERT_EQ(pcl::io::loadPCDFile(path, back), 0);
  EXPECT_EQ(back.width, 640u);
  EXPECT_EQ(back.height, 480u);
  EXPECT_EQ(countDifferences(s.cloud, back), 0u);
  std::remove(path.c_str());
  EXPECT_THROW(ts::writeScenePcd(s, "/nonexistent_dir_for_test/x.pcd"), std::runtime_error);
}

TEST(SceneGenerator, GroundTruthJsonMatchesScene)
{
  const ts::Scene s = ts::generateScene(4);
  const std::string path = tempPath("gt.json");
  ASSERT_TRUE(ts::writeGroundTruthJson(s, path));
  boost::property_tree::ptree pt;
  ASSERT_NO_THROW(boost::property_tree::read_json(path, pt));
  EXPECT_EQ(pt.get<uint32_t>("seed"), 4u);
  std::vector<float> plane;
  for (const auto& v : pt.get_child("table.plane_camera")) plane.push_back(v.second.get_value<float>());
  ASSERT_EQ(plane.size(), 4u);
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(plane[k], s.table_plane_camera[k], 1e-6f);
  std::vector<float> size;
  for (const auto& v : pt.get_child("table.size")) size.push_back(v.second.get_value<float>());
  ASSERT_EQ(size.size(), 2u);
  EXPECT_NEAR(size[0], s.world.table_size.x(), 1e-6f);
  EXPECT_NEAR(size[1], s.world.table_size.y(), 1e-6f);
  EXPECT_EQ(pt.get<int>("table.visible_points"), s.table_points);
  size_t i = 0;
  for (const auto& item : pt.get_child("objects"))
  {
    ASSERT_LT(i, s.world.objects.size());
    const auto& o = s.world.objects[i];
    const auto& j = item.second;
    EXPECT_EQ(j.get<uint32_t>("label"), o.label);
    EXPECT_EQ(j.get<std::string>("shape"), o.shape);
    EXPECT_EQ(j.get<int>("visible_points"), s.visible_points[i]);
    EXPECT_EQ(j.get<bool>("stacked"), o.stacked);
    std::vector<float> pos;
    for (const auto& v : j.get_child("pose_camera.position")) pos.push_back(v.second.get_value<float>());
    ASSERT_EQ(pos.size(), 3u);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(pos[k], s.objects_camera[i].pose.translation()[k], 1e-6f);
    std::vector<float> dims;
    for (const auto& v : j.get_child("dimensions")) dims.push_back(v.second.get_value<float>());
    ASSERT_EQ(dims.size(), 3u);
    EXPECT_NEAR(dims[2], o.dimensions.z(), 1e-6f);
    ++i;
  }
  EXPECT_EQ(i, s.world.objects.size());
  std::remove(path.c_str());
  EXPECT_FALSE(ts::writeGroundTruthJson(s, "/nonexistent_dir_for_test/gt.json"));
}

TEST(SceneGenerator, ObjectsInCameraFrameMatchWorld)
{
  const ts::Scene s = ts::generateScene(2);
  const Eigen::Isometry3f cam_from_base = s.camera.pose_in_base.inverse(Eigen::Isometry);
  for (size_t i = 0; i < s.world.objects.size(); ++i)
  {
    EXPECT_TRUE(s.objects_camera[i].pose.isApprox(cam_from_base * s.world.objects[i].pose, 1e-5f));
    EXPECT_EQ(s.objects_camera[i].label, s.world.objects[i].label);
  }
  // The table center lies on the reported plane.
  const Eigen::Vector3f center = cam_from_base * s.world.table_pose.translation();
  EXPECT_NEAR(s.table_plane_camera.head<3>().dot(center) + s.table_plane_camera.w(), 0.f, 1e-5f);
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
