#include <gtest/gtest.h>
#include <pcl/common/io.h>
#include <tabletop_segmentation/pipeline.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "synthetic.h"

namespace
{

using tabletop_test::Box;

/// For each true box label, the predicted label holding most of its pixels, and that share.
std::map<uint32_t, std::pair<uint32_t, double>> bestMatch(const tabletop_test::Scene& s,
                                                          const std::vector<uint32_t>& labels)
{
  std::map<uint32_t, std::map<uint32_t, int>> count;
  std::map<uint32_t, int> total;
  for (std::size_t i = 0; i < labels.size(); ++i)
    if (s.truth[i] >= 2)
    {
      ++count[s.truth[i]][labels[i]];
      ++total[s.truth[i]];
    }
  std::map<uint32_t, std::pair<uint32_t, double>> out;
  for (auto& kv : count)
  {
    uint32_t best = 0;
    int n = 0;
    for (auto& c : kv.second)
      if (c.first != 0 && c.second > n) best = c.first, n = c.second;
    out[kv.first] = {best, static_cast<double>(n) / total[kv.first]};
  }
  return out;
}

const tabletop::ObjectInfo* objectWithLabel(const std::vector<tabletop::ObjectInfo>& objs, uint32_t l)
{
  for (const auto& o : objs)
    if (o.label == l) return &o;
  return nullptr;
}

}  // namespace

TEST(Pipeline, FindsSeparateBoxesWithSizesColorsAndFullResolutionLabels)
{
  std::vector<Box> boxes = {{-0.25f, 0.05f, 0.10f, 0.16f, 0.12f, 0.3f, 0.f, 220, 40, 40},
                            {0.f, -0.05f, 0.08f, 0.08f, 0.20f, 0.f, 0.f, 40, 200, 40},
                            {0.25f, 0.05f, 0.14f, 0.10f, 0.06f, -0.5f, 0.f, 40, 40, 220}};
  const auto scene = tabletop_test::render(tabletop_test::tableFrame(40.f), boxes, 0.001f);
  tabletop::TabletopPipeline pipe;
  tabletop::PipelineResult<pcl::PointXYZRGB> r;
  pipe.process(scene.cloud, r);
  ASSERT_EQ(r.status, "ok");
  ASSERT_TRUE(r.plane.found);
  EXPECT_LT(std::acos(std::min(1.f, r.plane.coefficients.head<3>().dot(scene.up))) * 180 / M_PI, 1.0);
  ASSERT_EQ(r.objects.size(), 3u);
  ASSERT_EQ(r.labels.size(), scene.cloud.size());  // full resolution, same order

  const auto match = bestMatch(scene, r.labels);
  for (std::size_t k = 0; k < boxes.size(); ++k)
  {
    const auto m = match.at(static_cast<uint32_t>(2 + k));
    EXPECT_GT(m.second, 0.9) << "box " << k << " mostly labelled as one object";
    const tabletop::ObjectInfo* o = objectWithLabel(r.objects, m.first);
    ASSERT_NE(o, nullptr);
    // Dimensions within 1 cm (footprint sides in either order).
    const float a = std::max(o->box_dimensions.x(), o->box_dimensions.y());
    const float b = std::min(o->box_dimensions.x(), o->box_dimensions.y());
    EXPECT_NEAR(a, std::max(boxes[k].sx, boxes[k].sy), 0.01f) << "box " << k;
    EXPECT_NEAR(b, std::min(boxes[k].sx, boxes[k].sy), 0.01f) << "box " << k;
    EXPECT_NEAR(o->box_dimensions.z(), boxes[k].sz, 0.01f) << "box " << k;
    // Color kept.
    ASSERT_TRUE(o->has_color);
    EXPECT_NEAR(o->r, boxes[k].r, 3);
    EXPECT_NEAR(o->g, boxes[k].g, 3);
    EXPECT_NEAR(o->b, boxes[k].b, 3);
    EXPECT_EQ(o->point_count, o->indices.size());
    for (int i : o->indices) ASSERT_EQ(r.labels[i], o->label);
  }
  // Table points are not objects.
  std::size_t table = 0, table_as_object = 0;
  for (std::size_t i = 0; i < r.labels.size(); ++i)
    if (scene.truth[i] == 1) ++table, table_as_object += r.labels[i] != 0;
  EXPECT_LT(static_cast<double>(table_as_object) / table, 0.005);
  // Timings cover every stage.
  EXPECT_GE(r.timings.size(), 9u);
}

TEST(Pipeline, StackedBoxesAreSplitByTheRefinementAndMergedWithoutIt)
{
  // Documented behaviour: plain Euclidean clustering merges a box standing on another box;
  // the crease refinement (clusters.refine, on by default) separates them.
  std::vector<Box> boxes = {{0.f, 0.f, 0.22f, 0.22f, 0.10f, 0.f, 0.f, 200, 30, 30},
                            {0.f, 0.02f, 0.12f, 0.12f, 0.10f, 0.2f, 0.10f, 30, 30, 200}};
  const auto scene = tabletop_test::render(tabletop_test::tableFrame(40.f), boxes, 0.001f);
  tabletop::PipelineParams p;
  tabletop::PipelineResult<pcl::PointXYZRGB> r;
  tabletop::TabletopPipeline(p).process(scene.cloud, r);
  ASSERT_EQ(r.objects.size(), 2u);
  const auto match = bestMatch(scene, r.labels);
  EXPECT_NE(match.at(2).first, match.at(3).first);
  EXPECT_GT(match.at(2).second, 0.8);
  EXPECT_GT(match.at(3).second, 0.8);

  p.clusters.refine = false;
  tabletop::TabletopPipeline(p).process(scene.cloud, r);
  EXPECT_EQ(r.objects.size(), 1u);
}

TEST(Pipeline, TouchingBoxesOfDifferentHeightsAreSeparated)
{
  // Two boxes in contact, the short one set back by 3 cm: the step between them is a concave
  // crease. (Documented limit: boxes whose visible faces are flush and coplanar cannot be told
  // apart by geometry; they stay one object.)
  std::vector<Box> boxes = {{0.27f, 0.f, 0.12f, 0.12f, 0.18f, 0.f, 0.f, 200, 30, 30},
                            {0.15f, 0.03f, 0.12f, 0.12f, 0.08f, 0.f, 0.f, 30, 30, 200}};
  const auto scene = tabletop_test::render(tabletop_test::tableFrame(40.f), boxes, 0.001f);
  tabletop::PipelineResult<pcl::PointXYZRGB> r;
  tabletop::TabletopPipeline().process(scene.cloud, r);
  ASSERT_EQ(r.objects.size(), 2u);
  const auto match = bestMatch(scene, r.labels);
  EXPECT_NE(match.at(2).first, match.at(3).first);
}

TEST(Pipeline, XyzAndIntensityLayoutsWork)
{
  std::vector<Box> boxes = {{0.f, 0.f, 0.1f, 0.1f, 0.1f}};
  const auto scene = tabletop_test::render(tabletop_test::tableFrame(35.f), boxes);
  pcl::PointCloud<pcl::PointXYZ> xyz;
  pcl::PointCloud<pcl::PointXYZI> xyzi;
  pcl::copyPointCloud(scene.cloud, xyz);
  xyzi.resize(scene.cloud.size());
  xyzi.width = scene.cloud.width;
  xyzi.height = scene.cloud.height;
  for (std::size_t i = 0; i < xyzi.size(); ++i)
  {
    xyzi[i].x = scene.cloud[i].x, xyzi[i].y = scene.cloud[i].y, xyzi[i].z = scene.cloud[i].z;
    xyzi[i].intensity = scene.truth[i] >= 2 ? 0.75f : 0.25f;
  }
  tabletop::TabletopPipeline pipe;
  tabletop::PipelineResult<pcl::PointXYZ> r1;
  pipe.process(xyz, r1);
  ASSERT_EQ(r1.objects.size(), 1u);
  EXPECT_FALSE(r1.objects[0].has_color);
  tabletop::PipelineResult<pcl::PointXYZI> r2;
  pipe.process(xyzi, r2);
  ASSERT_EQ(r2.objects.size(), 1u);
  ASSERT_TRUE(r2.objects[0].has_intensity);
  EXPECT_NEAR(r2.objects[0].intensity, 0.75f, 0.01f);
}

TEST(Pipeline, BadInputsGiveEmptyResultsNotCrashes)
{
  tabletop::TabletopPipeline pipe;
  tabletop::PipelineResult<pcl::PointXYZRGB> r;

  pcl::PointCloud<pcl::PointXYZRGB> empty;
  pipe.process(empty, r);
  EXPECT_TRUE(r.objects.empty());
  EXPECT_EQ(r.status, "empty input");

  pcl::PointCloud<pcl::PointXYZRGB> nan(64, 48);
  for (auto& p : nan) p.x = p.y = p.z = std::numeric_limits<float>::quiet_NaN();
  pipe.process(nan, r);
  EXPECT_TRUE(r.objects.empty());
  EXPECT_EQ(r.labels.size(), nan.size());
  EXPECT_EQ(r.status, "no valid points");

  pcl::PointCloud<pcl::PointXYZRGB> one;
  pcl::PointXYZRGB p;
  p.x = 0, p.y = 0, p.z = 1;
  one.push_back(p);
  pipe.process(one, r);
  EXPECT_TRUE(r.objects.empty());
  EXPECT_EQ(r.status.rfind("no table", 0), 0u) << r.status;

  pcl::PointCloud<pcl::PointXYZRGB> huge;
  for (int i = 0; i < 1000; ++i)
  {
    p.x = 1e30f * (i % 7), p.y = -1e35f, p.z = std::numeric_limits<float>::max() / (i + 1);
    huge.push_back(p);
  }
  pipe.process(huge, r);
  EXPECT_TRUE(r.objects.empty());

  // A plane with nothing on it: a table, no objects.
  const auto bare = tabletop_test::render(tabletop_test::tableFrame(40.f), {});
  pipe.process(bare.cloud, r);
  EXPECT_TRUE(r.plane.found);
  EXPECT_TRUE(r.objects.empty());
  EXPECT_EQ(std::count(r.labels.begin(), r.labels.end(), 0u), static_cast<long>(r.labels.size()));
}

TEST(Pipeline, InvalidParametersAreRefusedAndOldOnesKept)
{
  tabletop::PipelineParams bad;
  bad.voxel_grid.leaf_y = 0;
  EXPECT_THROW(tabletop::TabletopPipeline{bad}, tabletop::InvalidParameter);
  tabletop::TabletopPipeline pipe;
  EXPECT_THROW(pipe.setParams(bad), tabletop::InvalidParameter);
  EXPECT_DOUBLE_EQ(std::get<tabletop::VoxelGridParams>(pipe.steps().find("voxel_grid")->params).leaf_y,
                   tabletop::VoxelGridParams().leaf_y);
}

TEST(Pipeline, LabelsByGridMatchLabelsByVoxelIndex)
{
  // The chain's last stage only has the labelled voxel centroids; it must label the
  // full-resolution points exactly as the composite pipeline does.
  std::vector<Box> boxes = {{-0.1f, 0.f, 0.1f, 0.1f, 0.1f}, {0.15f, 0.f, 0.08f, 0.12f, 0.15f}};
  const auto scene = tabletop_test::render(tabletop_test::tableFrame(40.f), boxes, 0.002f);
  tabletop::TabletopPipeline pipe;
  tabletop::PipelineResult<pcl::PointXYZRGB> r;
  pipe.process(scene.cloud, r);
  ASSERT_EQ(r.objects.size(), 2u);
  pcl::PointCloud<pcl::PointXYZRGBNormal> labelled;
  std::vector<uint32_t> vl;
  for (std::size_t k = 0; k < r.clusters.size(); ++k)
    for (int i : r.clusters[k])
    {
      labelled.push_back((*r.normals)[i]);
      vl.push_back(static_cast<uint32_t>(k + 1));
    }
  std::vector<uint32_t> by_grid;
  const tabletop::PipelineParams defaults;
  tabletop::propagateLabelsByGrid(scene.cloud, labelled, vl, defaults.voxel_grid, r.plane,
                                  static_cast<float>(0.5 * defaults.prism.height_min), by_grid);
  EXPECT_EQ(by_grid, r.labels);
}

// The normals on several threads give the pipeline's result of one thread: same clusters, labels
// and object properties, bit for bit. Touching and stacked boxes make the refinement split
// clusters. (The voxel grid stays on one thread here: a voxel split between its bands may differ in
// the last bit of its centroid.)
TEST(Pipeline, NormalsThreadCountDoesNotChangeTheResult)
{
  std::vector<Box> boxes = {{-0.25f, 0.05f, 0.10f, 0.16f, 0.12f, 0.3f, 0.f, 220, 40, 40},
                            {-0.15f, 0.05f, 0.10f, 0.10f, 0.10f, 0.f, 0.f, 40, 200, 40},
                            {0.1f, -0.05f, 0.12f, 0.12f, 0.08f, 0.f, 0.f, 40, 40, 220},
                            {0.1f, -0.05f, 0.08f, 0.08f, 0.08f, 0.f, 0.08f, 200, 200, 40},
                            {0.3f, 0.1f, 0.06f, 0.06f, 0.15f, 0.f, 0.f, 200, 40, 200}};
  const auto scene = tabletop_test::render(tabletop_test::tableFrame(35.f), boxes, 0.002f);
  tabletop::PipelineParams p;
  p.voxel_grid.num_threads = 1;
  p.normals.num_threads = 1;
  tabletop::PipelineResult<pcl::PointXYZRGB> one;
  tabletop::TabletopPipeline(p).process(scene.cloud, one);
  ASSERT_EQ(one.status, "ok");
  ASSERT_GE(one.objects.size(), 4u);
  for (const int threads : {2, 3, 0})
  {
    p.normals.num_threads = threads;
    tabletop::PipelineResult<pcl::PointXYZRGB> many;
    tabletop::TabletopPipeline(p).process(scene.cloud, many);
    EXPECT_TRUE(many.clusters == one.clusters) << threads << " threads";
    EXPECT_TRUE(many.labels == one.labels) << threads << " threads";
    ASSERT_EQ(many.objects.size(), one.objects.size()) << threads << " threads";
    for (std::size_t k = 0; k < one.objects.size(); ++k)
    {
      const auto &a = one.objects[k], &b = many.objects[k];
      EXPECT_EQ(a.point_count, b.point_count);
      EXPECT_TRUE(a.centroid == b.centroid) << "object " << k;
      EXPECT_TRUE(a.box_dimensions == b.box_dimensions) << "object " << k;
      EXPECT_TRUE(a.box_pose.matrix() == b.box_pose.matrix()) << "object " << k;
    }
  }
}
