// Several surfaces (max_surfaces): generated shelf scenes with two and three horizontal surfaces
// at different heights, objects on each (always runs: the project's own generator).
#include <gtest/gtest.h>
#include <tabletop_segmentation/pipeline.h>

#include <cmath>
#include <cstdio>

#include "generated_scene.h"
#include "scene/shelves.h"

namespace
{

using tabletop_test::colorCloud;
using tabletop_test::matchTruth;

/// Index of the generated surface a found plane is (normal within 5 deg, height within 3 cm at the
/// camera), or -1.
int truthSurface(const tabletop::scene::ShelfScene& s, const tabletop::TablePlane& plane)
{
  int best = -1;
  float best_d = 0.03f;
  for (std::size_t k = 0; k < s.surfaces.size(); ++k)
  {
    const Eigen::Vector4f& t = s.surfaces[k].plane_camera;
    if (plane.coefficients.head<3>().dot(t.head<3>()) < std::cos(5.0 * M_PI / 180.0)) continue;
    const float d = std::fabs(plane.coefficients[3] - t[3]);
    if (d < best_d) best_d = d, best = static_cast<int>(k);
  }
  return best;
}

struct Tally
{
  int scenes = 0, surfaces = 0, surfaces_found = 0, extra_surfaces = 0;
  int objects = 0, objects_on_own_surface = 0;
};

/// Runs the default list with max_surfaces 3 on `count` shelf scenes of `n` surfaces.
Tally runShelves(int n, uint32_t first_seed, int count)
{
  tabletop::PipelineParams params;
  params.plane.max_surfaces = tabletop::scene::kMaxShelfSurfaces;
  const tabletop::TabletopPipeline pipe(params);
  Tally t;
  for (uint32_t seed = first_seed; seed < first_seed + static_cast<uint32_t>(count); ++seed)
  {
    tabletop::scene::ShelfSpec spec;
    spec.seed = seed;
    spec.surfaces = n;
    spec.render.seed = seed;
    const tabletop::scene::ShelfScene s = tabletop::scene::generateShelfScene(spec);
    std::vector<uint32_t> gt;
    const auto cloud = colorCloud(s.scene.cloud, gt);
    tabletop::PipelineResult<pcl::PointXYZRGB> r;
    pipe.process(cloud, r);
    ++t.scenes;
    EXPECT_TRUE(r.plane.found) << "seed " << seed << ": " << r.status;
    EXPECT_EQ(r.more_planes.size(), r.more_hulls.size());
    EXPECT_EQ(r.more_planes.size(), r.more_above.size());
    // Found surface k -> generated surface.
    std::vector<int> to_truth{truthSurface(s, r.plane)};
    for (const auto& p : r.more_planes) to_truth.push_back(truthSurface(s, p));
    std::vector<bool> seen(s.surfaces.size(), false);
    for (int k : to_truth)
      if (k >= 0)
        seen[static_cast<std::size_t>(k)] = true;
      else
        ++t.extra_surfaces;
    for (std::size_t k = 0; k < seen.size(); ++k)
    {
      ++t.surfaces;
      t.surfaces_found += seen[k];
      if (!seen[k]) std::printf("seed %u, %d surfaces: %s not found\n", seed, n, s.surfaces[k].kind.c_str());
    }
    // Every object the camera sees well (300 points) is one result object (IoU >= 0.5) on its own surface.
    const auto& objects = s.scene.world.objects;
    for (std::size_t i = 0; i < objects.size(); ++i)
    {
      if (s.scene.visible_points[i] < 300) continue;
      ++t.objects;
      bool ok = false;
      for (const auto& o : r.objects)
        if (matchTruth(o, gt, 0.5) == objects[i].label)
        {
          EXPECT_LT(o.surface, to_truth.size());
          ok = o.surface < to_truth.size() && to_truth[o.surface] == s.object_surface[i];
          break;
        }
      t.objects_on_own_surface += ok;
      if (!ok) std::printf("seed %u, %d surfaces: object %u not found on its surface\n", seed, n, objects[i].label);
    }
  }
  std::printf("%d surfaces, %d scenes: %d of %d surfaces found (%d others), %d of %d objects on their own surface\n", n,
              t.scenes, t.surfaces_found, t.surfaces, t.extra_surfaces, t.objects_on_own_surface, t.objects);
  return t;
}

}  // namespace

TEST(Shelves, TwoSurfacesEveryObjectOnItsOwn)
{
  const Tally t = runShelves(2, 1, 15);
  EXPECT_EQ(t.surfaces_found, t.surfaces);
  EXPECT_EQ(t.extra_surfaces, 0);
  ASSERT_GT(t.objects, 0);
  EXPECT_GE(double(t.objects_on_own_surface), 0.95 * t.objects);
}

TEST(Shelves, ThreeSurfacesEveryObjectOnItsOwn)
{
  const Tally t = runShelves(3, 101, 15);
  EXPECT_EQ(t.surfaces_found, t.surfaces);
  EXPECT_EQ(t.extra_surfaces, 0);
  ASSERT_GT(t.objects, 0);
  EXPECT_GE(double(t.objects_on_own_surface), 0.95 * t.objects);
}

TEST(Shelves, OneSurfaceByDefault)
{
  tabletop::scene::ShelfSpec spec;
  spec.seed = 7;
  spec.surfaces = 3;
  const tabletop::scene::ShelfScene s = tabletop::scene::generateShelfScene(spec);
  std::vector<uint32_t> gt;
  const auto cloud = colorCloud(s.scene.cloud, gt);
  tabletop::PipelineResult<pcl::PointXYZRGB> r;
  tabletop::TabletopPipeline().process(cloud, r);
  ASSERT_TRUE(r.plane.found);
  EXPECT_TRUE(r.more_planes.empty());
  for (const auto& o : r.objects) EXPECT_EQ(o.surface, 0u);
}

TEST(Shelves, GeneratorIsSeededAndLabelsSurfaces)
{
  tabletop::scene::ShelfSpec spec;
  spec.seed = 3;
  spec.surfaces = 3;
  const auto a = tabletop::scene::generateShelfScene(spec);
  const auto b = tabletop::scene::generateShelfScene(spec);
  ASSERT_EQ(a.scene.cloud.size(), b.scene.cloud.size());
  for (std::size_t i = 0; i < a.scene.cloud.size(); ++i) ASSERT_EQ(a.scene.cloud[i].label, b.scene.cloud[i].label);
  ASSERT_EQ(a.surfaces.size(), 3u);
  ASSERT_EQ(a.object_surface.size(), a.scene.world.objects.size());
  for (std::size_t k = 0; k < a.surfaces.size(); ++k)
  {
    EXPECT_EQ(a.surfaces[k].label, k + 1);
    EXPECT_GT(a.surfaces[k].visible_points, 1000) << a.surfaces[k].kind;
  }
  for (int k : a.object_surface) EXPECT_TRUE(k >= 0 && k < 3);
  spec.surfaces = 4;
  EXPECT_THROW(tabletop::scene::generateShelfScene(spec), std::invalid_argument);
}
