// Step lists: the registry's checks (every kind of invalid list is refused with a message naming the
// step, its position and what is missing), the default list against the stages called one by one,
// the new steps (outlier removal, passthrough) and lists without a table.
#include <gtest/gtest.h>
#include <tabletop_segmentation/pipeline.h>
#include <tabletop_segmentation/steps.h>

#include <algorithm>
#include <fstream>
#include <random>
#include <set>
#include <sstream>

#include "synthetic.h"

namespace
{

using tabletop::InvalidParameter;
using tabletop::StepList;
using tabletop_test::Box;

/// The message of the InvalidParameter that f throws ("" when it throws none).
template <class F>
std::string refusal(F&& f)
{
  try
  {
    f();
  }
  catch (const InvalidParameter& e)
  {
    return e.what();
  }
  return "";
}

bool contains(const std::string& s, const std::string& part)
{
  return s.find(part) != std::string::npos;
}

/// The fixed pipeline as it was written before step lists: each stage called in turn, the glue
/// (crop of the voxel map, labels through the voxel index, half of height_min) spelt out.
std::vector<uint32_t> referenceLabels(const pcl::PointCloud<pcl::PointXYZRGB>& input, const tabletop::PipelineParams& P,
                                      std::size_t* num_objects)
{
  using namespace tabletop;
  VoxelGridResult<pcl::PointXYZRGB> voxels;
  voxelGrid(input, P.voxel_grid, voxels);
  const std::vector<int> kept = cropBoxIndices(voxels.cloud, P.crop);
  pcl::PointCloud<pcl::PointXYZRGB> cropped;
  cropped.header = input.header;
  cropped.sensor_origin_ = input.sensor_origin_;
  cropped.sensor_orientation_ = input.sensor_orientation_;
  for (int v : kept) cropped.push_back(voxels.cloud[v]);
  pcl::PointCloud<pcl::PointXYZRGBNormal> normals;
  estimateNormals(cropped, P.normals, normals, &input);
  std::vector<uint32_t> labels(input.size(), 0u);
  *num_objects = 0;
  if (cropped.empty()) return labels;
  const TablePlane plane = segmentTablePlane(normals, P.plane);
  if (!plane.found) return labels;
  const TableHull hull = computeTableHull(normals, plane.inliers, plane, P.hull);
  const std::vector<int> above = extractPrism(normals, plane, hull, P.prism);
  std::vector<std::vector<int>> clusters;
  if (!above.empty()) clusters = clusterObjects(normals, above, P.clusters, &plane);
  std::vector<uint32_t> voxel_labels(voxels.cloud.size(), 0u);
  for (std::size_t k = 0; k < clusters.size(); ++k)
    for (int i : clusters[k]) voxel_labels[kept[i]] = static_cast<uint32_t>(k + 1);
  propagateLabels(input, voxels.point_to_voxel, voxel_labels, plane, static_cast<float>(0.5 * P.prism.height_min),
                  labels);
  *num_objects = clusters.size();
  return labels;
}

tabletop_test::Scene clutteredScene(uint32_t seed = 1)
{
  std::vector<Box> boxes = {{-0.25f, 0.05f, 0.10f, 0.16f, 0.12f, 0.3f, 0.f, 220, 40, 40},
                            {-0.15f, 0.05f, 0.10f, 0.10f, 0.10f, 0.f, 0.f, 40, 200, 40},
                            {0.1f, -0.05f, 0.12f, 0.12f, 0.08f, 0.f, 0.f, 40, 40, 220},
                            {0.1f, -0.05f, 0.08f, 0.08f, 0.08f, 0.f, 0.08f, 200, 200, 40},
                            {0.3f, 0.1f, 0.06f, 0.06f, 0.15f, 0.f, 0.f, 200, 40, 200}};
  return tabletop_test::render(tabletop_test::tableFrame(35.f), boxes, 0.002f, 640, 480, 1.2f, 0.8f, seed);
}

/// Objects floating in free space (no table): boxes well apart, seen from 1 m.
pcl::PointCloud<pcl::PointXYZRGB> floatingObjects(int count, float spacing)
{
  pcl::PointCloud<pcl::PointXYZRGB> cloud;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-0.04f, 0.04f);
  for (int k = 0; k < count; ++k)
  {
    const float cx = (k - (count - 1) / 2.f) * spacing;
    for (int i = 0; i < 3000; ++i)
    {
      pcl::PointXYZRGB p;
      p.x = cx + u(rng);
      p.y = u(rng);
      p.z = 1.0f + u(rng);
      p.r = static_cast<uint8_t>(50 * k);
      p.g = 100;
      p.b = 200;
      cloud.push_back(p);
    }
  }
  cloud.width = static_cast<uint32_t>(cloud.size());
  cloud.height = 1;
  return cloud;
}

}  // namespace

TEST(StepList, DefaultListIsTheFixedPipeline)
{
  const StepList list = StepList::defaults();
  ASSERT_EQ(list.size(), 7u);
  EXPECT_EQ(list.describe(), "voxel_grid, crop, normals, plane, hull, prism, clusters");
  EXPECT_TRUE(list.provides() & tabletop::kClusters);
  EXPECT_TRUE(list.notes().empty());
}

TEST(StepList, DefaultListGivesTheLabelsOfTheStagesCalledOneByOne)
{
  for (uint32_t seed : {1u, 2u, 3u})
  {
    const auto scene = clutteredScene(seed);
    const tabletop::PipelineParams params;
    std::size_t n = 0;
    const std::vector<uint32_t> expected = referenceLabels(scene.cloud, params, &n);
    ASSERT_GE(n, 4u);
    tabletop::PipelineResult<pcl::PointXYZRGB> r;
    tabletop::TabletopPipeline(StepList::defaults(params)).process(scene.cloud, r);
    EXPECT_EQ(r.status, "ok");
    EXPECT_EQ(r.objects.size(), n);
    EXPECT_TRUE(r.labels == expected) << "seed " << seed;
    // The timings name the steps in order, the clusters' labels and objects after them.
    std::vector<std::string> names;
    for (const auto& t : r.timings) names.push_back(t.name);
    EXPECT_EQ(names, (std::vector<std::string>{"voxel_grid", "crop", "normals", "plane", "hull", "prism", "clusters",
                                               "labels", "objects"}));
  }
}

TEST(StepList, YamlListWithNamesSectionsAndSetRoundTrips)
{
  const std::string text = R"(
pipeline:
  - voxel_grid: {leaf_x: 0.01, leaf_y: 0.01, leaf_z: 0.01}
  - name: near
    crop: {max_z: 1.6}
  - name: far
    crop: {min_z: 0.3}
  - outlier_removal: {method: statistical, mean_k: 16, stddev: 1.5}
  - normals: {radius: 0.02}
  - table_plane: {}
  - table_hull: {scale: 0.98}
  - prism: {height_min: 0.01, height_max: 0.6}
  - clusters: {tolerance: 0.02}
clusters: {min_cluster_size: 40}
)";
  StepList list = StepList::fromYaml(text);
  EXPECT_EQ(list.describe(),
            "voxel_grid, near (crop), far (crop), outlier_removal, normals, plane, hull, prism, clusters");
  EXPECT_DOUBLE_EQ(std::get<tabletop::CropParams>(list.find("near")->params).max_z, 1.6);
  EXPECT_DOUBLE_EQ(std::get<tabletop::CropParams>(list.find("far")->params).min_z, 0.3);
  EXPECT_DOUBLE_EQ(std::get<tabletop::HullParams>(list.find("hull")->params).scale, 0.98);
  EXPECT_EQ(std::get<tabletop::ClusterParams>(list.find("clusters")->params).min_cluster_size, 40);
  list.set("near.max_z=1.2");
  list.set("clusters.tolerance=0.015");
  EXPECT_DOUBLE_EQ(std::get<tabletop::CropParams>(list.find("near")->params).max_z, 1.2);
  const StepList again = StepList::fromYaml(list.toYaml());
  EXPECT_EQ(again.toYaml(), list.toYaml());
  EXPECT_DOUBLE_EQ(std::get<tabletop::ClusterParams>(again.find("clusters")->params).tolerance, 0.015);
}

TEST(StepList, EveryKindOfInvalidListIsRefusedNamingTheStep)
{
  // A plane before normals.
  std::string why = refusal([] { StepList::fromYaml("[voxel_grid, plane, hull]"); });
  EXPECT_TRUE(contains(why, "step 2 'plane'")) << why;
  EXPECT_TRUE(contains(why, "needs normals")) << why;
  EXPECT_TRUE(contains(why, "add a normals step")) << why;
  // A prism without a table.
  why = refusal([] { StepList::fromNames("voxel_grid,normals,prism,clusters"); });
  EXPECT_TRUE(contains(why, "step 3 'prism'") && contains(why, "table") && contains(why, "hull")) << why;
  // A hull without a plane.
  why = refusal([] { StepList::fromNames("normals,hull"); });
  EXPECT_TRUE(contains(why, "step 2 'hull'") && contains(why, "needs table")) << why;
  // An unknown step.
  why = refusal([] { StepList::fromYaml("pipeline: [voxel_grid, smooth, clusters]"); });
  EXPECT_TRUE(contains(why, "step 2") && contains(why, "unknown step type 'smooth'") && contains(why, "voxel_grid"))
      << why;
  // An unknown parameter (a misspelling), with the known ones listed.
  why = refusal([] { StepList::fromYaml("pipeline: [{clusters: {tolerence: 0.02}}]"); });
  EXPECT_TRUE(contains(why, "step 1 'clusters'") && contains(why, "tolerence") && contains(why, "unknown parameter") &&
              contains(why, "tolerance"))
      << why;
  // A value out of range, and one that does not parse.
  why = refusal([] { StepList::fromYaml("pipeline: [{voxel_grid: {leaf_x: 0}}]"); });
  EXPECT_TRUE(contains(why, "step 1 'voxel_grid'") && contains(why, "leaf_x") && contains(why, "range")) << why;
  why = refusal([] { StepList::fromYaml("pipeline: [{clusters: {min_cluster_size: many}}]"); });
  EXPECT_TRUE(contains(why, "min_cluster_size") && contains(why, "not an integer")) << why;
  // An inconsistent pair of values.
  why = refusal([] { StepList::fromNames("voxel_grid,crop").set("crop.min_x=6"); });
  EXPECT_TRUE(contains(why, "min_x") && contains(why, "greater")) << why;
  // Two steps of one name, an empty list, two types in one step, malformed YAML, no list.
  why = refusal([] { StepList::fromYaml("[crop, crop]"); });
  EXPECT_TRUE(contains(why, "step 2 'crop'") && contains(why, "already used")) << why;
  EXPECT_TRUE(contains(refusal([] { StepList::fromYaml("pipeline: []"); }), "empty"));
  why = refusal([] { StepList::fromYaml("[{crop: {}, clusters: {}}]"); });
  EXPECT_TRUE(contains(why, "step 1") && contains(why, "two step types")) << why;
  EXPECT_TRUE(contains(refusal([] { StepList::fromYaml("pipeline: [crop"); }), "malformed YAML"));
  EXPECT_TRUE(contains(refusal([] { StepList::fromYaml("crop: {}"); }), "no 'pipeline' list"));
  // A section that names no step of the list (a misspelt step name next to the list).
  why = refusal([] { StepList::fromYaml("pipeline: [voxel_grid, clusters]\nclustres: {tolerance: 0.01}"); });
  EXPECT_TRUE(contains(why, "clustres") && contains(why, "voxel_grid, clusters")) << why;
  // Conflicts: a voxel grid after the table, normals twice, clusters twice.
  why = refusal([] { StepList::fromNames("normals,plane,voxel_grid"); });
  EXPECT_TRUE(contains(why, "step 3 'voxel_grid'") && contains(why, "cannot come after")) << why;
  EXPECT_FALSE(refusal([] { StepList::fromNames("normals,normals"); }).empty());
  EXPECT_FALSE(refusal([] { StepList::fromNames("clusters,clusters"); }).empty());
  // --set of a step that is not in the list, or a malformed assignment.
  why = refusal([] { StepList::defaults().set("cluster.tolerance=0.1"); });
  EXPECT_TRUE(contains(why, "no step named 'cluster'")) << why;
  EXPECT_TRUE(contains(refusal([] { StepList::defaults().set("tolerance=0.1"); }), "STEP.PARAM=VALUE"));
  // A field the input's point type does not have, when the type is known.
  const StepList intensity = StepList::fromYaml("[{passthrough: {field: intensity, min: 0, max: 1}}, clusters]");
  why = refusal([&] { intensity.check(tabletop::PointLayout::XYZRGB); });
  EXPECT_TRUE(contains(why, "step 1 'passthrough'") && contains(why, "intensity") && contains(why, "xyzrgb")) << why;
  EXPECT_TRUE(refusal([&] { intensity.check(tabletop::PointLayout::XYZI); }).empty());
  why = refusal(
      [] { StepList::fromYaml("[{passthrough: {field: normal_z}}, normals]").check(tabletop::PointLayout::XYZ); });
  EXPECT_TRUE(contains(why, "needs normals")) << why;
}

TEST(StepList, AFailedSetKeepsTheList)
{
  StepList list = StepList::defaults();
  EXPECT_THROW(list.set("clusters.tolerance=-1"), InvalidParameter);
  EXPECT_DOUBLE_EQ(std::get<tabletop::ClusterParams>(list.find("clusters")->params).tolerance, 0.02);
}

TEST(Steps, FieldMissingAtRunTimeStopsTheFrameNamingIt)
{
  const auto scene = clutteredScene();
  tabletop::PipelineResult<pcl::PointXYZRGB> r;
  tabletop::TabletopPipeline(StepList::fromYaml("[voxel_grid, {passthrough: {field: intensity}}, clusters]"))
      .process(scene.cloud, r);
  EXPECT_TRUE(contains(r.status, "passthrough") && contains(r.status, "intensity")) << r.status;
  EXPECT_TRUE(r.objects.empty());
  EXPECT_EQ(r.labels.size(), scene.cloud.size());
  EXPECT_EQ(std::count(r.labels.begin(), r.labels.end(), 0u), static_cast<long>(r.labels.size()));
}

TEST(Steps, PassthroughOnZIsTheCropOnZ)
{
  const auto scene = clutteredScene();
  tabletop::PipelineResult<pcl::PointXYZRGB> a, b;
  tabletop::TabletopPipeline(StepList::fromYaml("[voxel_grid, {crop: {min_z: 0.9, max_z: 1.3}}, normals, clusters]"))
      .process(scene.cloud, a);
  tabletop::TabletopPipeline(
      StepList::fromYaml("[voxel_grid, {passthrough: {field: z, min: 0.9, max: 1.3}}, normals, clusters]"))
      .process(scene.cloud, b);
  ASSERT_GT(a.cropped->size(), 1000u);
  EXPECT_LT(a.cropped->size(), b.voxels->cloud.size());
  EXPECT_TRUE(a.labels == b.labels);
  // On colour: only the red box's points pass r >= 210.
  tabletop::PipelineResult<pcl::PointXYZRGB> red;
  tabletop::TabletopPipeline(StepList::fromYaml("[{passthrough: {field: r, min: 210, max: 255}}, clusters]"))
      .process(scene.cloud, red);
  ASSERT_EQ(red.objects.size(), 1u) << red.status;
  EXPECT_EQ(red.objects[0].r, 220);
}

TEST(Steps, OutlierRemovalDropsIsolatedPointsAndKeepsTheObjects)
{
  // A dense blob and a sprinkle of isolated points around it.
  pcl::PointCloud<pcl::PointXYZ> cloud;
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> blob(-0.05f, 0.05f), wide(-0.5f, 0.5f);
  for (int i = 0; i < 4000; ++i) cloud.push_back(pcl::PointXYZ(blob(rng), blob(rng), 1.f + blob(rng)));
  for (int i = 0; i < 40; ++i) cloud.push_back(pcl::PointXYZ(0.2f + std::abs(wide(rng)), wide(rng), 1.f + wide(rng)));
  for (const char* method : {"statistical", "radius"})
  {
    tabletop::OutlierRemovalParams p;
    p.method = method;
    p.radius = 0.02;
    p.min_neighbors = 3;
    const std::vector<int> kept = tabletop::outlierRemovalIndices(cloud, p);
    const long inliers = std::count_if(kept.begin(), kept.end(), [](int i) { return i < 4000; });
    const long outliers = static_cast<long>(kept.size()) - inliers;
    EXPECT_GT(inliers, 3800) << method;
    EXPECT_LE(outliers, 2) << method;
    p.negative = true;
    EXPECT_EQ(tabletop::outlierRemovalIndices(cloud, p).size() + kept.size(), cloud.size()) << method;
  }
  // In the default list after crop it thins the cloud; the table and the boxes are still found.
  const auto scene = clutteredScene();
  tabletop::PipelineResult<pcl::PointXYZRGB> plain, filtered;
  tabletop::TabletopPipeline().process(scene.cloud, plain);
  StepList list = StepList::fromNames("voxel_grid,crop,outlier_removal,normals,plane,hull,prism,clusters");
  tabletop::TabletopPipeline(list).process(scene.cloud, filtered);
  EXPECT_EQ(filtered.status, "ok");
  EXPECT_GE(filtered.objects.size(), 4u);
  EXPECT_LT(filtered.cropped->size(), plain.cropped->size());
  EXPECT_GT(filtered.cropped->size(), plain.cropped->size() * 8 / 10);
}

TEST(Steps, NoTableListClustersObjectsInFreeSpaceAtFullResolution)
{
  const auto cloud = floatingObjects(3, 0.3f);
  const StepList list = StepList::fromNames("voxel_grid,crop,clusters");
  EXPECT_FALSE(list.notes().empty());  // clusters not refined, no table
  tabletop::PipelineResult<pcl::PointXYZRGB> r;
  tabletop::TabletopPipeline(list).process(cloud, r);
  EXPECT_EQ(r.status, "ok");
  ASSERT_EQ(r.objects.size(), 3u);
  ASSERT_EQ(r.labels.size(), cloud.size());
  // Every point of a blob carries that blob's label, and the three labels differ.
  std::set<uint32_t> seen;
  for (int k = 0; k < 3; ++k)
  {
    const uint32_t l = r.labels[k * 3000];
    EXPECT_NE(l, 0u);
    seen.insert(l);
    for (int i = 0; i < 3000; ++i) ASSERT_EQ(r.labels[k * 3000 + i], l) << "blob " << k << " point " << i;
  }
  EXPECT_EQ(seen.size(), 3u);
  for (const auto& o : r.objects)
  {
    EXPECT_EQ(o.point_count, 3000u);
    EXPECT_NEAR(o.centroid.z(), 1.0f, 0.01f);
  }
  // Without any reducing step the labels still have one entry per input point.
  tabletop::PipelineResult<pcl::PointXYZRGB> direct;
  tabletop::TabletopPipeline(StepList::fromNames("clusters")).process(cloud, direct);
  EXPECT_EQ(direct.objects.size(), 3u);
  EXPECT_EQ(direct.labels.size(), cloud.size());
}

TEST(Steps, BadInputGivesEmptyResultsWithStatus)
{
  const StepList list = StepList::defaults();
  pcl::PointCloud<pcl::PointXYZ> empty;
  tabletop::PipelineResult<pcl::PointXYZ> r;
  tabletop::TabletopPipeline(list).process(empty, r);
  EXPECT_EQ(r.status, "empty input");
  EXPECT_TRUE(r.labels.empty());
  pcl::PointCloud<pcl::PointXYZ> nans(4, 4, pcl::PointXYZ(NAN, NAN, NAN));
  tabletop::TabletopPipeline(list).process(nans, r);
  EXPECT_EQ(r.status, "no valid points");
  EXPECT_EQ(r.labels.size(), 16u);
  ASSERT_TRUE(r.normals && r.cropped && r.voxels);
}

TEST(Steps, ChainOfFramesGivesTheListsResult)
{
  // The chain's nodelets each run one step on a copy of the frame they got: the same result.
  const auto scene = clutteredScene();
  const StepList list = StepList::defaults();
  auto input = std::make_shared<const pcl::PointCloud<pcl::PointXYZRGB>>(scene.cloud);
  auto frame = tabletop::Frame<pcl::PointXYZRGB>::begin(input);
  for (const auto& step : list.steps())
  {
    const tabletop::Frame<pcl::PointXYZRGB> received = frame;  // what the next nodelet gets
    tabletop::Frame<pcl::PointXYZRGB> copy = received;
    tabletop::runStep(step, copy);
    frame = copy;
    EXPECT_EQ(received.input.get(), frame.input.get());  // no copy of the input along the way
  }
  tabletop::finishFrame(frame);
  tabletop::PipelineResult<pcl::PointXYZRGB> r;
  tabletop::TabletopPipeline(list).process(scene.cloud, r);
  EXPECT_TRUE(*frame.labels == r.labels);
  EXPECT_EQ(frame.objects->size(), r.objects.size());
}

TEST(StepList, DocReferenceIsGeneratedFromTheRegistry)
{
  // doc/pipelines.md holds stepReferenceMarkdown() between its markers (regenerate with
  // `tabletop_segment --list-steps`), so the documented parameters cannot drift from the code.
  std::ifstream in(TABLETOP_SOURCE_DIR "/doc/pipelines.md");
  ASSERT_TRUE(in) << "doc/pipelines.md is missing";
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string doc = ss.str();
  const std::string begin = "<!-- generated: tabletop_segment --list-steps -->\n";
  const std::string end = "<!-- end of generated -->";
  const auto b = doc.find(begin);
  const auto e = doc.find(end);
  ASSERT_NE(b, std::string::npos);
  ASSERT_NE(e, std::string::npos);
  EXPECT_EQ(doc.substr(b + begin.size(), e - b - begin.size()), tabletop::stepReferenceMarkdown())
      << "regenerate the section with: tabletop_segment --list-steps";
}

TEST(StepList, ShippedExampleListsLoadAndRun)
{
  const auto scene = clutteredScene();
  for (const char* name : {"default", "outlier_removal", "no_table", "shelves"})
  {
    SCOPED_TRACE(name);
    const StepList list = StepList::fromFile(std::string(TABLETOP_SOURCE_DIR "/config/pipelines/") + name + ".yaml");
    tabletop::PipelineResult<pcl::PointXYZRGB> r;
    tabletop::TabletopPipeline(list).process(scene.cloud, r);
    EXPECT_EQ(r.status, "ok");
    EXPECT_GE(r.objects.size(), 1u);
  }
  // The shipped default list is the built-in default.
  EXPECT_EQ(StepList::fromFile(TABLETOP_SOURCE_DIR "/config/pipelines/default.yaml").toYaml(),
            StepList::defaults().toYaml());
}

TEST(StepList, ConfigSectionsLieBelowTheListsOwnValues)
{
  // defaults < a config's sections < the list's own values < the sections next to the list < --set
  StepList list =
      StepList::fromYaml("pipeline: [{crop: {max_z: 1.6}}, clusters]\nclusters: {tolerance: 0.03}", "list",
                         "crop: {max_z: 5.0, min_z: 0.5}\nclusters: {tolerance: 0.01, min_cluster_size: 50}\n"
                         "normals: {radius: 0.03}",
                         "config");
  const auto& crop = std::get<tabletop::CropParams>(list.find("crop")->params);
  EXPECT_DOUBLE_EQ(crop.max_z, 1.6);
  EXPECT_DOUBLE_EQ(crop.min_z, 0.5);
  const auto& clusters = std::get<tabletop::ClusterParams>(list.find("clusters")->params);
  EXPECT_DOUBLE_EQ(clusters.tolerance, 0.03);
  EXPECT_EQ(clusters.min_cluster_size, 50);
  // A misspelt key in a config section of a step of the list is refused, naming the config.
  const std::string why =
      refusal([] { StepList::fromYaml("[crop, clusters]", "list", "clusters: {tolerence: 0.01}", "config.yaml"); });
  EXPECT_TRUE(contains(why, "config.yaml") && contains(why, "tolerence")) << why;
}
