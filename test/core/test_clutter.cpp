// Cluttered generated tables (tabletop_make_scene --clutter, scene_clutter.h): the generator makes
// what it promises, and the default pipeline separates touching, stacked and partly hidden objects
// on 50 seeded scenes (always runs: no external data).
//
// TABLETOP_CLUTTER_VERBOSE=1 prints, per scene, each predicted object that covers more than one
// ground-truth object and how those objects are related (touching, stacked, flush pair, apart).
#include <gtest/gtest.h>
#include <tabletop_segmentation/pipeline.h>

#include <algorithm>
#include <cstdlib>
#include <map>
#include <set>

#include "generated_scene.h"
#include "scene/scene_clutter.h"
#include "tools/metrics.h"

namespace
{

namespace ts = tabletop::scene;

const ts::Object* byLabel(const ts::World& w, uint32_t label)
{
  for (const auto& o : w.objects)
    if (o.label == label) return &o;
  return nullptr;
}

std::string relation(const ts::World& w, uint32_t a, uint32_t b)
{
  const ts::Object *oa = byLabel(w, a), *ob = byLabel(w, b);
  if (!oa || !ob) return "?";
  if (oa->supported_by == b || ob->supported_by == a) return "stacked";
  if (std::count(oa->touching_labels.begin(), oa->touching_labels.end(), b))
    return oa->dimensions == ob->dimensions && oa->shape == "box" ? "flush" : "touching";
  return "apart";
}

/// Predicted objects covering (with at least 20 % of a ground-truth object's points, at least 100
/// points) more than one ground-truth object, with the relations of those objects.
std::string merges(const ts::Scene& s, const std::vector<uint32_t>& gt, const std::vector<uint32_t>& pred)
{
  std::map<uint32_t, std::map<uint32_t, int>> overlap;
  std::map<uint32_t, int> gt_size;
  for (std::size_t i = 0; i < gt.size(); ++i)
  {
    if (gt[i] >= ts::kFirstObjectLabel) ++gt_size[gt[i]];
    if (pred[i] > 0 && gt[i] >= ts::kFirstObjectLabel) ++overlap[pred[i]][gt[i]];
  }
  std::string out;
  for (const auto& [p, m] : overlap)
  {
    std::vector<uint32_t> big;
    for (const auto& [g, n] : m)
      if (n >= 100 && n * 5 >= gt_size[g]) big.push_back(g);
    if (big.size() < 2) continue;
    out += " [";
    for (std::size_t i = 0; i < big.size(); ++i)
      for (std::size_t j = i + 1; j < big.size(); ++j)
        out += std::to_string(big[i]) + "-" + std::to_string(big[j]) + ":" + relation(s.world, big[i], big[j]) + " ";
    out += "]";
  }
  return out;
}

}  // namespace

TEST(ClutterGenerator, MakesDenseStackedTouchingAndFlushScenes)
{
  int stacked3 = 0, flush = 0, with_stacks = 0, scenes = 0;
  for (uint32_t seed = 1; seed <= 50; ++seed)
  {
    const ts::World w = ts::generateClutterWorld({seed, 12, 25});
    ++scenes;
    ASSERT_GE(w.objects.size(), 12u) << "seed " << seed;
    ASSERT_LE(w.objects.size(), 25u) << "seed " << seed;
    int touching = 0, stacked = 0;
    for (std::size_t i = 0; i < w.objects.size(); ++i)
    {
      const ts::Object& o = w.objects[i];
      EXPECT_EQ(o.label, ts::kFirstObjectLabel + ts::kLabelStep * i);
      touching += o.touching;
      if (o.stacked)
      {
        ++stacked;
        const ts::Object* below = byLabel(w, o.supported_by);
        ASSERT_NE(below, nullptr);
        EXPECT_EQ(below->shape, "box");
        // It stands on the top face of the one below.
        const float top_of_below = below->pose.translation().z() + 0.5f * below->dimensions.z();
        EXPECT_NEAR(o.pose.translation().z() - 0.5f * o.dimensions.z(), top_of_below, 1e-4f);
        if (below->stacked) ++stacked3;
      }
      for (uint32_t t : o.touching_labels)
      {
        const ts::Object* other = byLabel(w, t);
        ASSERT_NE(other, nullptr);
        if (other->shape == "box" && o.shape == "box" && other->dimensions == o.dimensions) ++flush;
      }
    }
    EXPECT_GE(touching, 2) << "seed " << seed;
    with_stacks += stacked > 0;
  }
  EXPECT_GT(stacked3, 5);        // stacks three high in some scenes
  EXPECT_GT(flush, 2 * scenes);  // a flush pair of equal boxes (counted from both sides) in every scene
  EXPECT_GT(with_stacks, scenes / 2);

  // Deterministic, and seeds differ.
  const ts::World a = ts::generateClutterWorld({7, 12, 25}), b = ts::generateClutterWorld({7, 12, 25});
  ASSERT_EQ(a.objects.size(), b.objects.size());
  for (std::size_t i = 0; i < a.objects.size(); ++i) EXPECT_TRUE(a.objects[i].pose.isApprox(b.objects[i].pose));
  const ts::World c = ts::generateClutterWorld({8, 12, 25});
  EXPECT_FALSE(c.objects.size() == a.objects.size() && c.objects[0].pose.isApprox(a.objects[0].pose));

  EXPECT_THROW(ts::generateClutterWorld({1, 0, 5}), std::invalid_argument);
  EXPECT_THROW(ts::generateClutterWorld({1, 10, 5}), std::invalid_argument);
  EXPECT_THROW(ts::generateClutterWorld({1, 12, ts::kMaxClutterObjects + 1}), std::invalid_argument);
}

TEST(ClutterScenes, FiftySeededScenesAtIoU50And75)
{
  const bool verbose = std::getenv("TABLETOP_CLUTTER_VERBOSE") != nullptr;
  tabletop::TabletopPipeline pipe;
  tabletop::Totals at50, at75;
  tabletop::MetricOptions strict;
  strict.match_iou = 0.75;
  std::map<std::string, int> merged_by_relation;
  for (uint32_t seed = 1; seed <= 50; ++seed)
  {
    const ts::Scene s = ts::generateClutterScene(seed);
    std::vector<uint32_t> gt;
    const auto cloud = tabletop_test::colorCloud(s.cloud, gt);
    tabletop::PipelineResult<pcl::PointXYZRGB> r;
    pipe.process(cloud, r);
    ASSERT_TRUE(r.plane.found) << "seed " << seed << ": " << r.status;
    ASSERT_EQ(r.labels.size(), cloud.size());
    const tabletop::SceneScore sc = tabletop::scoreScene(gt, r.labels);
    at50.add(sc);
    at75.add(tabletop::scoreScene(gt, r.labels, strict));
    const std::string m = merges(s, gt, r.labels);
    for (const char* rel : {"stacked", "flush", "touching", "apart"})
    {
      const std::string key = std::string(":") + rel;
      for (std::size_t p = m.find(key); p != std::string::npos; p = m.find(key, p + 1)) ++merged_by_relation[rel];
    }
    if (verbose)
      std::printf("seed %u: %zu objects, %zu matches of %zu;%s\n", seed, s.world.objects.size(), sc.matches,
                  sc.gt_segments, m.c_str());
  }
  std::printf("clutter IoU 0.5: %s\nclutter IoU 0.75: %s\n", tabletop::formatCounts(at50).c_str(),
              tabletop::formatCounts(at75).c_str());
  std::printf("merged pairs:");
  for (const auto& [rel, n] : merged_by_relation) std::printf(" %s %d", rel.c_str(), n);
  std::printf("\n");
  EXPECT_GE(at50.f1(), 0.90);
  EXPECT_GE(at75.f1(), 0.80);
  EXPECT_LT(at50.tablePercent(), 1.0);
}

namespace
{

/// A table with the given objects (table frame poses: x y on the top, z of the bottom), seen by the default camera.
ts::Scene sceneWith(const std::vector<ts::Object>& objects_in_table, uint32_t seed)
{
  ts::World w = ts::generateWorld({seed, 0, 0});
  for (std::size_t i = 0; i < objects_in_table.size(); ++i)
  {
    ts::Object o = objects_in_table[i];
    o.label = ts::kFirstObjectLabel + ts::kLabelStep * static_cast<uint32_t>(i);
    o.pose = w.table_pose * o.pose;
    w.objects.push_back(o);
  }
  ts::RenderSpec rs;
  rs.seed = seed;
  return ts::render(w, ts::defaultCamera(w, seed), rs);
}

ts::Object box(float x, float y, float z_bottom, const Eigen::Vector3f& dims, uint8_t r, uint8_t g, uint8_t b)
{
  ts::Object o;
  o.shape = "box";
  o.dimensions = dims;
  o.pose = Eigen::Isometry3f::Identity();
  o.pose.translation() = Eigen::Vector3f(x, y, z_bottom + 0.5f * dims.z());
  o.r = r, o.g = g, o.b = b;
  return o;
}

std::size_t matchedObjects(const ts::Scene& s)
{
  std::vector<uint32_t> gt;
  const auto cloud = tabletop_test::colorCloud(s.cloud, gt);
  tabletop::TabletopPipeline pipe;
  tabletop::PipelineResult<pcl::PointXYZRGB> r;
  pipe.process(cloud, r);
  const tabletop::SceneScore sc = tabletop::scoreScene(gt, r.labels);
  return sc.matches == sc.gt_segments && sc.pred_segments == sc.gt_segments ? sc.matches : 0;
}

}  // namespace

// No crease where they meet: only the colour tells the objects apart (splitByColour).
TEST(ClutterCues, FlushObjectsOfDifferentColoursAreSeparated)
{
  const Eigen::Vector3f dims(0.10f, 0.10f, 0.12f);
  for (uint32_t seed = 1; seed <= 5; ++seed)
  {
    // Two equal boxes side by side, faces in one plane.
    EXPECT_EQ(matchedObjects(
                  sceneWith({box(-0.05f, 0.f, 0.f, dims, 220, 40, 40), box(0.05f, 0.f, 0.f, dims, 40, 60, 220)}, seed)),
              2u)
        << "flush pair, seed " << seed;
    // A box on a box of the same footprint: its sides continue the lower box's.
    EXPECT_EQ(matchedObjects(
                  sceneWith({box(0.f, 0.f, 0.f, dims, 40, 200, 60), box(0.f, 0.f, 0.12f, dims, 230, 200, 30)}, seed)),
              2u)
        << "flush stack, seed " << seed;
    // One box alone stays one (its shaded faces are one colour).
    EXPECT_EQ(matchedObjects(sceneWith({box(0.f, 0.f, 0.f, dims, 200, 120, 40)}, seed)), 1u) << "single, seed " << seed;
  }
}
