// The steps after the objects: primitives, track (ids) and mesh. Their place in a list (after
// clusters, once each), their parameters (the core's defaults, ranges, YAML and --set), and that
// running them as steps gives what the core functions give, in one process and along a chain of
// frames; the track step's ids persist across frames and across copies of the list.
#include <gtest/gtest.h>
#include <tabletop_segmentation/pipeline.h>
#include <tabletop_segmentation/steps.h>

#include <set>

#include "synthetic.h"

namespace
{

using tabletop::InvalidParameter;
using tabletop::StepList;
using tabletop::StepType;
using tabletop_test::Box;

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

const char* const kFull = "voxel_grid,crop,normals,plane,hull,prism,clusters,primitives,track,mesh";

tabletop_test::Scene scene(uint32_t seed = 1)
{
  std::vector<Box> boxes = {{-0.2f, 0.05f, 0.10f, 0.16f, 0.12f, 0.3f, 0.f, 220, 40, 40},
                            {0.1f, -0.05f, 0.12f, 0.12f, 0.08f, 0.f, 0.f, 40, 40, 220},
                            {0.3f, 0.1f, 0.06f, 0.06f, 0.15f, 0.f, 0.f, 200, 40, 200}};
  return tabletop_test::render(tabletop_test::tableFrame(35.f), boxes, 0.002f, 640, 480, 1.2f, 0.8f, seed);
}

}  // namespace

TEST(ResultSteps, RegisteredAfterTheObjectsWithTheCoresDefaults)
{
  for (const char* name : {"primitives", "track", "mesh", "ids", "meshes"})
    EXPECT_NE(tabletop::findStepType(name), nullptr) << name;
  const StepList list = StepList::fromNames(kFull);
  EXPECT_TRUE(list.provides() & tabletop::kPrimitives);
  EXPECT_TRUE(list.provides() & tabletop::kIds);
  EXPECT_TRUE(list.provides() & tabletop::kMeshes);
  // The default list leaves them out (doc/pipelines.md: their cost), so its result has none.
  const StepList defaults = StepList::defaults();
  EXPECT_FALSE(defaults.provides() & (tabletop::kPrimitives | tabletop::kIds | tabletop::kMeshes));

  // The steps' defaults are the core functions' defaults.
  const tabletop::PrimitiveParams prim = tabletop::PrimitiveStepParams().core();
  EXPECT_FLOAT_EQ(prim.table_thickness, tabletop::PrimitiveParams().table_thickness);
  EXPECT_FLOAT_EQ(prim.outline_spacing, tabletop::PrimitiveParams().outline_spacing);
  EXPECT_FLOAT_EQ(prim.trim, tabletop::PrimitiveParams().trim);
  const tabletop::TrackerParams track = tabletop::TrackStepParams().core();
  EXPECT_FLOAT_EQ(track.max_distance, tabletop::TrackerParams().max_distance);
  EXPECT_EQ(track.hold_frames, tabletop::TrackerParams().hold_frames);
  const tabletop::MeshParams mesh = tabletop::MeshStepParams().core();
  EXPECT_FLOAT_EQ(mesh.max_edge, tabletop::MeshParams().max_edge);
  EXPECT_EQ(mesh.pixel_step, tabletop::MeshParams().pixel_step);
  EXPECT_FLOAT_EQ(mesh.search_radius, tabletop::MeshParams().search_radius);
  EXPECT_EQ(mesh.max_points, tabletop::MeshParams().max_points);
}

TEST(ResultSteps, MisplacedOrBadStepsAreRefusedNamingThem)
{
  std::string why = refusal([] { StepList::fromNames("voxel_grid,normals,primitives"); });
  EXPECT_TRUE(contains(why, "step 3 'primitives'")) << why;
  EXPECT_TRUE(contains(why, "needs clusters")) << why;
  EXPECT_TRUE(contains(why, "add a clusters step before it")) << why;
  why = refusal([] { StepList::fromNames("clusters,track,crop"); });
  EXPECT_TRUE(contains(why, "step 3 'crop'")) << why;
  EXPECT_TRUE(contains(why, "clusters")) << why;
  why = refusal([] { StepList::fromYaml("pipeline: [clusters, mesh, {name: mesh2, mesh: {}}]"); });
  EXPECT_TRUE(contains(why, "step 3 'mesh2'")) << why;
  EXPECT_TRUE(contains(why, "meshes")) << why;
  why = refusal([] { StepList::fromNames("clusters,primitives,clusters"); });
  EXPECT_TRUE(contains(why, "step 3")) << why;

  StepList list = StepList::fromNames(kFull);
  why = refusal([&] { list.set("mesh.pixel_step=0"); });
  EXPECT_TRUE(contains(why, "pixel_step")) << why;
  why = refusal([&] { list.set("track.max_distance=-1"); });
  EXPECT_TRUE(contains(why, "max_distance")) << why;
  why = refusal([&] { list.set("primitives.thickness=0.1"); });
  EXPECT_TRUE(contains(why, "unknown parameter")) << why;
  EXPECT_TRUE(contains(why, "table_thickness")) << why;
  // A failed set keeps the list; a good one lands.
  EXPECT_EQ(std::get<tabletop::MeshStepParams>(list.find("mesh")->params).pixel_step, 1);
  list.set("mesh.pixel_step=2");
  EXPECT_EQ(std::get<tabletop::MeshStepParams>(list.find("mesh")->params).pixel_step, 2);
}

TEST(ResultSteps, YamlWithTheirParametersRoundTrips)
{
  const StepList list = StepList::fromYaml(
      "pipeline:\n"
      "  - voxel_grid: {}\n"
      "  - normals: {}\n"
      "  - plane: {}\n"
      "  - hull: {}\n"
      "  - prism: {}\n"
      "  - clusters: {}\n"
      "  - primitives: {table_thickness: 0.03}\n"
      "  - name: tracker\n"
      "    ids: {hold_frames: 4}\n"
      "  - meshes: {max_edge: 0.015}\n"
      "tracker: {max_distance: 0.02}\n");
  ASSERT_EQ(list.size(), 9u);
  EXPECT_EQ(list[7].type, StepType::Track);
  EXPECT_EQ(list[8].name, "mesh");
  EXPECT_DOUBLE_EQ(std::get<tabletop::PrimitiveStepParams>(list[6].params).table_thickness, 0.03);
  EXPECT_EQ(std::get<tabletop::TrackStepParams>(list[7].params).hold_frames, 4);
  EXPECT_DOUBLE_EQ(std::get<tabletop::TrackStepParams>(list[7].params).max_distance, 0.02);
  EXPECT_DOUBLE_EQ(std::get<tabletop::MeshStepParams>(list[8].params).max_edge, 0.015);
  const StepList again = StepList::fromYaml(list.toYaml());
  EXPECT_EQ(again.toYaml(), list.toYaml());
}

TEST(ResultSteps, StepsGiveWhatTheCoreFunctionsGive)
{
  const auto s = scene();
  const StepList list = StepList::fromNames(kFull);
  tabletop::PipelineResult<pcl::PointXYZRGB> r;
  tabletop::TabletopPipeline(list).process(s.cloud, r);
  ASSERT_EQ(r.status, "ok");
  ASSERT_EQ(r.objects.size(), 3u);
  const std::vector<tabletop::Primitive> prims = tabletop::fitPrimitives(s.cloud, r.objects);
  ASSERT_EQ(r.primitives.size(), prims.size());
  for (std::size_t k = 0; k < prims.size(); ++k)
  {
    EXPECT_EQ(r.primitives[k].type, prims[k].type);
    EXPECT_TRUE(r.primitives[k].dimensions.isApprox(prims[k].dimensions));
    EXPECT_NE(r.primitives[k].type, tabletop::Primitive::Type::None);
  }
  EXPECT_EQ(r.table_primitive.type, tabletop::Primitive::Type::Box);
  EXPECT_TRUE(r.table_primitive.dimensions.isApprox(tabletop::tablePrimitive(r.hull).dimensions));
  const std::vector<tabletop::TriangleMesh> meshes = tabletop::objectMeshes(s.cloud, r.objects);
  ASSERT_EQ(r.meshes.size(), meshes.size());
  for (std::size_t k = 0; k < meshes.size(); ++k)
  {
    EXPECT_FALSE(r.meshes[k].empty());
    EXPECT_EQ(r.meshes[k].triangles, meshes[k].triangles);
  }
  ASSERT_EQ(r.ids.size(), 3u);
  std::set<uint32_t> ids;
  for (const auto& id : r.ids)
  {
    ids.insert(id.id);
    EXPECT_EQ(id.age, 1u);
  }
  EXPECT_EQ(ids, (std::set<uint32_t>{1, 2, 3}));
  // Each step has its timing, under its name.
  std::set<std::string> timed;
  for (const auto& t : r.timings) timed.insert(t.name);
  for (const char* name : {"primitives", "track", "mesh"}) EXPECT_TRUE(timed.count(name)) << name;
}

TEST(ResultSteps, IdsPersistAcrossFramesAndCopiesOfTheList)
{
  auto s = scene();
  const StepList list = StepList::fromNames("voxel_grid,crop,normals,plane,hull,prism,clusters,track");
  s.cloud.header.frame_id = "camera";
  std::vector<uint32_t> first;
  for (int frame = 0; frame < 5; ++frame)
  {
    s.cloud.header.stamp = 1000000u * (frame + 1);
    // The composite copies its list every frame: copies share the tracks.
    const StepList copy = list;
    tabletop::PipelineResult<pcl::PointXYZRGB> r;
    tabletop::TabletopPipeline(copy).process(s.cloud, r);
    ASSERT_EQ(r.ids.size(), 3u);
    std::vector<uint32_t> ids;
    for (const auto& id : r.ids)
    {
      ids.push_back(id.id);
      EXPECT_EQ(id.age, static_cast<uint32_t>(frame + 1));
    }
    if (frame == 0)
      first = ids;
    else
      EXPECT_EQ(ids, first) << "frame " << frame;
  }
  // A stamp going back (a bag played again) starts over, without reusing ids.
  s.cloud.header.stamp = 1;
  tabletop::PipelineResult<pcl::PointXYZRGB> r;
  tabletop::TabletopPipeline(list).process(s.cloud, r);
  ASSERT_EQ(r.ids.size(), 3u);
  for (const auto& id : r.ids)
  {
    EXPECT_EQ(id.age, 1u);
    EXPECT_GT(id.id, 3u);
  }
  // Another list (a new step) has tracks of its own.
  tabletop::PipelineResult<pcl::PointXYZRGB> fresh;
  tabletop::TabletopPipeline(StepList::fromNames("voxel_grid,crop,normals,plane,hull,prism,clusters,track"))
      .process(s.cloud, fresh);
  ASSERT_EQ(fresh.ids.size(), 3u);
  for (const auto& id : fresh.ids) EXPECT_LE(id.id, 3u);
}

TEST(ResultSteps, ChainOfFramesGivesTheListsResult)
{
  const auto s = scene(2);
  const StepList list = StepList::fromNames(kFull);
  auto input = std::make_shared<const pcl::PointCloud<pcl::PointXYZRGB>>(s.cloud);
  auto frame = tabletop::Frame<pcl::PointXYZRGB>::begin(input);
  for (const auto& step : list.steps())
  {
    tabletop::Frame<pcl::PointXYZRGB> copy = frame;  // what the next nodelet gets
    tabletop::runStep(step, copy);
    frame = copy;
  }
  tabletop::finishFrame(frame);
  ASSERT_TRUE(frame.primitives && frame.ids && frame.meshes && frame.table_primitive);
  tabletop::PipelineResult<pcl::PointXYZRGB> r;
  tabletop::TabletopPipeline(StepList::fromNames(kFull)).process(s.cloud, r);
  ASSERT_EQ(frame.primitives->size(), r.primitives.size());
  for (std::size_t k = 0; k < r.primitives.size(); ++k) EXPECT_EQ((*frame.primitives)[k].type, r.primitives[k].type);
  ASSERT_EQ(frame.meshes->size(), r.meshes.size());
  EXPECT_EQ(frame.ids->size(), r.ids.size());
}

TEST(ResultSteps, FramesWithoutObjectsGiveEmptyResults)
{
  // No table: the frame stops before the objects, the later steps pass it on.
  pcl::PointCloud<pcl::PointXYZ> nans(4, 4, pcl::PointXYZ(NAN, NAN, NAN));
  tabletop::PipelineResult<pcl::PointXYZ> r;
  tabletop::TabletopPipeline(StepList::fromNames(kFull)).process(nans, r);
  EXPECT_EQ(r.status, "no valid points");
  EXPECT_TRUE(r.primitives.empty());
  EXPECT_TRUE(r.ids.empty());
  EXPECT_TRUE(r.meshes.empty());
  EXPECT_EQ(r.table_primitive.type, tabletop::Primitive::Type::None);
}

TEST(ResultSteps, ShippedRobotListIsTheDefaultWithTheThreeSteps)
{
  const StepList list = StepList::fromFile(TABLETOP_SOURCE_DIR "/config/pipelines/robot.yaml");
  const StepList defaults = StepList::defaults();
  ASSERT_EQ(list.size(), defaults.size() + 3);
  // The same steps with the same parameters first: the default list's YAML begins the robot list's.
  const std::string yaml = list.toYaml(), head = defaults.toYaml();
  EXPECT_EQ(yaml.substr(0, head.size()), head);
  EXPECT_EQ(list[defaults.size()].type, StepType::Primitives);
  EXPECT_EQ(list[defaults.size() + 1].type, StepType::Track);
  EXPECT_EQ(list[defaults.size() + 2].type, StepType::Mesh);
  tabletop::PipelineResult<pcl::PointXYZRGB> r;
  tabletop::TabletopPipeline(list).process(scene().cloud, r);
  EXPECT_EQ(r.status, "ok");
  EXPECT_EQ(r.primitives.size(), r.objects.size());
  EXPECT_EQ(r.ids.size(), r.objects.size());
  EXPECT_EQ(r.meshes.size(), r.objects.size());
}
