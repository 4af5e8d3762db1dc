// Stable ids on sequences of generated frames: a static camera (30 frames, new noise in each),
// a camera moving around the table with the objects expressed in the world's base frame, and an
// object taken away and put back (its id is kept within the hold time, never given to another).
#include <gtest/gtest.h>
#include <tabletop_segmentation/pipeline.h>
#include <tabletop_segmentation/tracker.h>

#include <map>
#include <set>

#include "generated_scene.h"
#include "scene/scene_generator.h"

namespace
{

namespace sc = tabletop::scene;

sc::World cleanWorld(uint32_t seed)
{
  sc::WorldSpec spec;
  spec.seed = seed;
  spec.min_objects = 3;
  spec.max_objects = 5;
  spec.allow_stacked = false;
  spec.allow_touching = false;  // objects the pipeline separates in every frame
  return sc::generateWorld(spec);
}

/// One frame: the ground-truth label and tracked id of each object found (IoU >= 0.5 with one),
/// centroids mapped by to_fixed before matching.
std::map<uint32_t, tabletop::TrackedId> frame(const tabletop::TabletopPipeline& pipe, tabletop::ObjectTracker& tracker,
                                              const sc::World& world, const sc::Camera& camera, uint32_t noise_seed,
                                              bool fixed_frame = true)
{
  sc::RenderSpec spec;
  spec.seed = noise_seed;
  const sc::Scene s = sc::render(world, camera, spec);
  std::vector<uint32_t> gt;
  const auto cloud = tabletop_test::colorCloud(s.cloud, gt);
  tabletop::PipelineResult<pcl::PointXYZRGB> r;
  pipe.process(cloud, r);
  std::vector<Eigen::Vector3f> centroids;
  for (const auto& o : r.objects)
    centroids.push_back(fixed_frame ? Eigen::Vector3f(camera.pose_in_base * o.centroid) : o.centroid);
  const auto ids = tracker.update(centroids);
  std::map<uint32_t, tabletop::TrackedId> out;
  for (std::size_t k = 0; k < r.objects.size(); ++k)
    if (const uint32_t label = tabletop_test::matchTruth(r.objects[k], gt, 0.5)) out[label] = ids[k];
  return out;
}

}  // namespace

TEST(Tracker, IdsStayOverThirtyStaticFrames)
{
  const tabletop::TabletopPipeline pipe;
  tabletop::ObjectTracker tracker;
  const sc::World world = cleanWorld(5);
  const sc::Camera camera = sc::defaultCamera(world, 5);
  const auto first = frame(pipe, tracker, world, camera, 100);
  ASSERT_GE(first.size(), 3u);
  std::set<uint32_t> first_ids;
  for (const auto& [label, t] : first)
  {
    EXPECT_EQ(t.age, 1u);
    first_ids.insert(t.id);
  }
  EXPECT_EQ(first_ids.size(), first.size());  // distinct
  for (uint32_t f = 1; f < 30; ++f)
  {
    const auto now = frame(pipe, tracker, world, camera, 100 + f);
    for (const auto& [label, t] : first)
    {
      ASSERT_TRUE(now.count(label)) << "frame " << f << " lost object " << label;
      EXPECT_EQ(now.at(label).id, t.id) << "frame " << f << " object " << label;
      EXPECT_EQ(now.at(label).age, f + 1) << "frame " << f << " object " << label;
    }
  }
}

TEST(Tracker, IdsStayWhileTheCameraMovesInTheBaseFrame)
{
  const tabletop::TabletopPipeline pipe;
  tabletop::ObjectTracker tracker;
  const sc::World world = cleanWorld(8);
  // 72 views around the table, 5 degrees apart: a robot's head circling it. 20 consecutive ones.
  const std::vector<sc::Camera> views = sc::viewpointsAround(world, 72, 8);
  std::map<uint32_t, std::set<uint32_t>> ids_of;  // ground-truth label -> the ids it was given
  std::map<uint32_t, int> seen;
  for (int v = 0; v < 20; ++v)
    for (const auto& [label, t] : frame(pipe, tracker, world, views[v], 200 + v))
    {
      ids_of[label].insert(t.id);
      ++seen[label];
    }
  int steady = 0;
  for (const auto& [label, ids] : ids_of)
  {
    if (seen[label] < 10) continue;  // mostly out of view
    ++steady;
    EXPECT_EQ(ids.size(), 1u) << "object " << label << " seen in " << seen[label] << " frames got " << ids.size()
                              << " ids";
  }
  EXPECT_GE(steady, 3);
}

TEST(Tracker, CameraFrameCentroidsOfAMovingCameraDoNotMatch)
{
  // The same sequence matched in the camera frame: the objects move by more than max_distance
  // from one view to the next, so they keep getting new ids (why a fixed frame is needed).
  const tabletop::TabletopPipeline pipe;
  tabletop::ObjectTracker tracker;
  const sc::World world = cleanWorld(8);
  const std::vector<sc::Camera> views = sc::viewpointsAround(world, 72, 8);
  std::set<uint32_t> ids;
  for (int v = 0; v < 6; v += 2)
    for (const auto& [label, t] : frame(pipe, tracker, world, views[v], 300 + v, false)) ids.insert(t.id);
  EXPECT_GT(ids.size(), 6u);
}

TEST(Tracker, RemovedObjectKeepsItsIdWithinTheHoldTimeAndNobodyElseGetsIt)
{
  const tabletop::TabletopPipeline pipe;
  const sc::World world = cleanWorld(5);
  const sc::Camera camera = sc::defaultCamera(world, 5);
  sc::World without = world;
  const uint32_t removed = without.objects.front().label;
  without.objects.erase(without.objects.begin());

  for (int hold : {3, 10})
  {
    tabletop::TrackerParams params;
    params.hold_frames = hold;
    tabletop::ObjectTracker tracker(params);
    std::map<uint32_t, uint32_t> id_of;
    for (uint32_t f = 0; f < 5; ++f)
      for (const auto& [label, t] : frame(pipe, tracker, world, camera, 400 + f)) id_of[label] = t.id;
    ASSERT_TRUE(id_of.count(removed));
    const uint32_t old_id = id_of[removed];
    // Gone for 6 frames: more than 3, fewer than 10.
    for (uint32_t f = 0; f < 6; ++f)
      for (const auto& [label, t] : frame(pipe, tracker, without, camera, 500 + f))
      {
        EXPECT_NE(t.id, old_id) << "object " << label << " got the id of the removed object";
        EXPECT_EQ(t.id, id_of[label]) << "object " << label;
      }
    const auto back = frame(pipe, tracker, world, camera, 600);
    ASSERT_TRUE(back.count(removed));
    if (hold == 10)
      EXPECT_EQ(back.at(removed).id, old_id) << "back within the hold time";
    else
    {
      EXPECT_NE(back.at(removed).id, old_id) << "back after the hold time: a new object";
      EXPECT_EQ(back.at(removed).age, 1u);
      for (const auto& [label, id] : id_of) EXPECT_NE(back.at(removed).id, id) << "an id given before was reused";
    }
  }
}

TEST(Tracker, RejectsBadParametersAndSkipsNonFiniteCentroids)
{
  tabletop::TrackerParams bad;
  bad.max_distance = 0.f;
  EXPECT_THROW(tabletop::ObjectTracker{bad}, std::invalid_argument);
  bad.max_distance = 0.05f;
  bad.hold_frames = -1;
  EXPECT_THROW(tabletop::ObjectTracker{bad}, std::invalid_argument);

  tabletop::ObjectTracker tracker;
  const float nan = std::nanf("");
  auto a = tracker.update({Eigen::Vector3f(0, 0, 1), Eigen::Vector3f(nan, 0, 1)});
  EXPECT_NE(a[0].id, a[1].id);
  EXPECT_EQ(tracker.size(), 1u);
  auto b = tracker.update({Eigen::Vector3f(0.01f, 0, 1), Eigen::Vector3f(nan, 0, 1)});
  EXPECT_EQ(b[0].id, a[0].id);
  EXPECT_EQ(b[0].age, 2u);
  EXPECT_NE(b[1].id, a[1].id);
  // Two objects swapping places within reach: each takes the nearest remembered one.
  tabletop::ObjectTracker two;
  auto c = two.update({Eigen::Vector3f(0, 0, 1), Eigen::Vector3f(0.06f, 0, 1)});
  auto d = two.update({Eigen::Vector3f(0.055f, 0, 1), Eigen::Vector3f(0.004f, 0, 1)});
  EXPECT_EQ(d[0].id, c[1].id);
  EXPECT_EQ(d[1].id, c[0].id);
}
