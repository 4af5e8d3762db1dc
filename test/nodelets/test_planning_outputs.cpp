// rostest client for what a robot takes from the composite directly: the ~segment service (a
// given cloud, the next published cloud, timeout, malformed requests), the primitives, ids and
// meshes in the objects, ~collision_scene, ~mesh_markers and ~label_image (pixel for pixel the
// labels cloud). The composite runs under /tabletop (launch/tabletop.launch composite:=true) with
// ~primitives, ~track_ids and ~meshes on (segment_service.test), or the chain with primitives, track
// and mesh steps (segment_chain.test; ~action names its action). Also the ~find_objects action: result, feedback,
// cancel. Every wait is on a message or a call, with a timeout.
#include <actionlib/client/simple_action_client.h>
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <shape_msgs/SolidPrimitive.h>
#include <tabletop_segmentation/FindObjectsAction.h>
#include <tabletop_segmentation/ObjectArray.h>
#include <tabletop_segmentation/Segment.h>
#include <visualization_msgs/MarkerArray.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <future>
#include <map>
#include <mutex>
#include <set>
#include <vector>

#include "test_scene.h"

namespace
{

using tabletop_segmentation::ObjectArray;
using tabletop_segmentation::Segment;

const ros::Time kStamp(1797133225, 408474291);

template <class M>
class Latest
{
public:
  Latest(ros::NodeHandle& nh, const std::string& topic) { sub_ = nh.subscribe(topic, 50, &Latest::cb, this); }
  /// The message with this stamp (received so far or within the timeout), or null.
  boost::shared_ptr<const M> waitFor(const ros::Time& stamp, double timeout = 20.0)
  {
    std::unique_lock<std::mutex> lock(mutex_);
    boost::shared_ptr<const M> found;
    cv_.wait_for(lock, std::chrono::duration<double>(timeout),
                 [&]
                 {
                   for (const auto& m : msgs_)
                     if (stampOf(*m) == stamp) return bool(found = m);
                   return false;
                 });
    return found;
  }

private:
  static ros::Time stampOf(const M& m) { return m.header.stamp; }
  void cb(const boost::shared_ptr<const M>& m)
  {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      msgs_.push_back(m);
    }
    cv_.notify_all();
  }
  ros::Subscriber sub_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<boost::shared_ptr<const M>> msgs_;
};

template <>
ros::Time Latest<visualization_msgs::MarkerArray>::stampOf(const visualization_msgs::MarkerArray& m)
{
  return m.markers.empty() ? ros::Time() : m.markers.front().header.stamp;
}

/// A cloud publisher that waits (condition variable, timeout) for its subscriber count.
class CloudPublisher
{
public:
  explicit CloudPublisher(ros::NodeHandle& nh)
  {
    auto changed = [this](const ros::SingleSubscriberPublisher&) { cv_.notify_all(); };
    pub_ = nh.advertise<sensor_msgs::PointCloud2>("/scene/points", 5, changed, changed);
  }
  bool waitSubscribers(bool any, double timeout)
  {
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_for(lock, std::chrono::duration<double>(timeout),
                        [&] { return (pub_.getNumSubscribers() > 0) == any; });
  }
  void publish(const sensor_msgs::PointCloud2& c) { pub_.publish(c); }

private:
  ros::Publisher pub_;
  std::mutex mutex_;
  std::condition_variable cv_;
};

const tabletop_test::Scene& scene()
{
  static const tabletop_test::Scene s = tabletop_test::defaultScene();
  return s;
}

sensor_msgs::PointCloud2 cloudAt(const ros::Time& stamp)
{
  static const sensor_msgs::PointCloud2 c = tabletop_test::render(scene());
  sensor_msgs::PointCloud2 out = c;
  out.header.stamp = stamp;
  return out;
}

bool call(Segment& srv)
{
  ros::ServiceClient client = ros::NodeHandle().serviceClient<Segment>("/tabletop/segment");
  if (!client.waitForExistence(ros::Duration(30.0))) return false;
  return client.call(srv);
}

/// Each box of the scene has an object whose primitive is a box of the box's size (1.5 cm).
void checkPrimitives(const ObjectArray& a)
{
  ASSERT_EQ(a.objects.size(), scene().boxes.size()) << a.status;
  EXPECT_EQ(a.table.primitive.type, shape_msgs::SolidPrimitive::BOX);
  ASSERT_EQ(a.table.primitive.dimensions.size(), 3u);
  EXPECT_GT(a.table.primitive.dimensions[0], 0.3);
  for (const auto& box : scene().boxes)
  {
    const Eigen::Vector3f center = scene().table_in_camera * box.center;
    const tabletop_segmentation::Object* best = nullptr;
    double best_d = 1e9;
    for (const auto& o : a.objects)
    {
      const Eigen::Vector3f c(o.primitive_pose.position.x, o.primitive_pose.position.y, o.primitive_pose.position.z);
      if ((c - center).norm() < best_d) best_d = (c - center).norm(), best = &o;
    }
    ASSERT_NE(best, nullptr);
    EXPECT_LT(best_d, 0.02);
    ASSERT_EQ(best->primitive.type, shape_msgs::SolidPrimitive::BOX);
    ASSERT_EQ(best->primitive.dimensions.size(), 3u);
    std::vector<double> got = {best->primitive.dimensions[0], best->primitive.dimensions[1]};
    std::vector<double> want = {box.size.x(), box.size.y()};
    std::sort(got.begin(), got.end());
    std::sort(want.begin(), want.end());
    EXPECT_NEAR(got[0], want[0], 0.015);
    EXPECT_NEAR(got[1], want[1], 0.015);
    EXPECT_NEAR(best->primitive.dimensions[2], box.size.z(), 0.015);
    EXPECT_GT(best->id, 0u);
    EXPECT_GT(best->mesh.triangles.size(), 100u);
    for (const auto& t : best->mesh.triangles)
      for (uint32_t v : t.vertex_indices) ASSERT_LT(v, best->mesh.vertices.size());
  }
}

}  // namespace

TEST(Segment, GivenCloud)
{
  Segment srv;
  srv.request.cloud = cloudAt(kStamp);
  ASSERT_TRUE(call(srv));
  EXPECT_TRUE(srv.response.success) << srv.response.status;
  EXPECT_EQ(srv.response.status, "ok");
  EXPECT_EQ(srv.response.result.header.stamp, kStamp);
  EXPECT_EQ(srv.response.result.header.frame_id, "camera_rgb_optical_frame");
  checkPrimitives(srv.response.result);
}

TEST(Segment, NextPublishedCloudWithLazySubscription)
{
  ros::NodeHandle nh;
  CloudPublisher pub(nh);
  // Nobody listens to an output: the composite is not subscribed to its input.
  EXPECT_FALSE(pub.waitSubscribers(true, 1.0)) << "subscribed to the input while nobody asks";
  auto pending = std::async(std::launch::async,
                            []
                            {
                              Segment srv;
                              srv.request.timeout = 20.0;
                              const bool ok = call(srv);
                              return std::make_pair(ok, srv.response);
                            });
  // The waiting request subscribes the input; the next cloud is its answer.
  ASSERT_TRUE(pub.waitSubscribers(true, 20.0)) << "the waiting request did not subscribe the input";
  const ros::Time stamp(1797133300, 5);
  // Published until the request is answered: the first may cross the new connection's handshake.
  for (int k = 0; k < 40 && pending.wait_for(std::chrono::milliseconds(500)) != std::future_status::ready; ++k)
    pub.publish(cloudAt(stamp));
  ASSERT_EQ(pending.wait_for(std::chrono::seconds(5)), std::future_status::ready);
  const auto [ok, res] = pending.get();
  ASSERT_TRUE(ok);
  EXPECT_TRUE(res.success) << res.status;
  EXPECT_EQ(res.result.header.stamp, stamp);
  checkPrimitives(res.result);
  // Answered and nobody listening: the input is given up again.
  EXPECT_TRUE(pub.waitSubscribers(false, 20.0)) << "the input stayed subscribed after the request";
}

TEST(Segment, TimesOutCleanlyWhenNoCloudComes)
{
  Segment srv;
  srv.request.timeout = 0.5;
  ASSERT_TRUE(call(srv));
  EXPECT_FALSE(srv.response.success);
  EXPECT_EQ(srv.response.status.rfind("timeout: no cloud on /scene/points", 0), 0u) << srv.response.status;
  EXPECT_TRUE(srv.response.result.objects.empty());
  Segment dflt;  // timeout 0: the default (~segment_timeout, 1.5 s in this test)
  ASSERT_TRUE(call(dflt));
  EXPECT_FALSE(dflt.response.success);
  EXPECT_NE(dflt.response.status.find("within 1.5 s"), std::string::npos) << dflt.response.status;
}

TEST(Segment, MalformedRequestsGetAClearStatus)
{
  Segment shorter;
  shorter.request.cloud = cloudAt(kStamp);
  shorter.request.cloud.data.resize(shorter.request.cloud.data.size() / 2);
  ASSERT_TRUE(call(shorter));
  EXPECT_FALSE(shorter.response.success);
  EXPECT_EQ(shorter.response.status.rfind("invalid request: ", 0), 0u) << shorter.response.status;
  EXPECT_EQ(shorter.response.result.header.stamp, kStamp);

  Segment no_xyz;
  no_xyz.request.cloud = cloudAt(kStamp);
  for (auto& f : no_xyz.request.cloud.fields)
    if (f.name == "x") f.name = "u";
  ASSERT_TRUE(call(no_xyz));
  EXPECT_FALSE(no_xyz.response.success);
  EXPECT_EQ(no_xyz.response.status.rfind("invalid request: ", 0), 0u) << no_xyz.response.status;

  Segment negative;
  negative.request.timeout = -1.0;
  ASSERT_TRUE(call(negative));
  EXPECT_FALSE(negative.response.success);
  EXPECT_EQ(negative.response.status.rfind("invalid request: timeout", 0), 0u) << negative.response.status;
}

TEST(Outputs, LabelImageCollisionSceneMeshesAndStableIds)
{
  ros::NodeHandle nh;
  Latest<ObjectArray> objects(nh, "/tabletop/objects");
  Latest<sensor_msgs::PointCloud2> labels(nh, "/tabletop/labels");
  Latest<sensor_msgs::Image> image(nh, "/tabletop/label_image");
  Latest<visualization_msgs::MarkerArray> scene_markers(nh, "/tabletop/collision_scene");
  Latest<visualization_msgs::MarkerArray> meshes(nh, "/tabletop/mesh_markers");
  CloudPublisher pub(nh);
  // Warm up until the pipeline answers (the lazy input subscribes once our subscribers connect).
  bool up = false;
  for (int k = 1; k <= 30 && !up; ++k)
  {
    pub.publish(cloudAt(ros::Time(2000 + k, 0)));
    up = image.waitFor(ros::Time(2000 + k, 0), 2.0) && objects.waitFor(ros::Time(2000 + k, 0), 0.5);
  }
  ASSERT_TRUE(up) << "no answer to warm-up frames";

  std::vector<std::vector<uint32_t>> ids;
  for (int f = 0; f < 5; ++f)
  {
    const ros::Time stamp(2100 + f, 0);
    pub.publish(cloudAt(stamp));
    auto a = objects.waitFor(stamp);
    ASSERT_TRUE(a);
    std::vector<std::pair<uint32_t, uint32_t>> by_label;
    for (const auto& o : a->objects) by_label.emplace_back(o.label, o.id);
    std::sort(by_label.begin(), by_label.end());
    std::vector<uint32_t> frame_ids;
    for (const auto& p : by_label) frame_ids.push_back(p.second);
    ids.push_back(frame_ids);
    if (f > 0)
    {
      for (const auto& o : a->objects) EXPECT_GE(o.age, uint32_t(f + 1));
    }
  }
  for (std::size_t f = 1; f < ids.size(); ++f) EXPECT_EQ(ids[f], ids[0]) << "ids changed in frame " << f;

  const ros::Time stamp(2200, 0);
  pub.publish(cloudAt(stamp));
  auto a = objects.waitFor(stamp);
  auto l = labels.waitFor(stamp);
  auto img = image.waitFor(stamp);
  auto cs = scene_markers.waitFor(stamp);
  auto mm = meshes.waitFor(stamp);
  ASSERT_TRUE(a && l && img && cs && mm);
  checkPrimitives(*a);

  // The label image is the labels cloud's label field, pixel for pixel.
  EXPECT_EQ(img->header.frame_id, l->header.frame_id);
  ASSERT_EQ(img->encoding, "mono16");
  ASSERT_EQ(img->width, l->width);
  ASSERT_EQ(img->height, l->height);
  int offset = -1;
  for (const auto& f : l->fields)
    if (f.name == "label") offset = int(f.offset);
  ASSERT_GE(offset, 0);
  std::size_t labelled = 0;
  for (std::size_t i = 0; i < std::size_t(l->width) * l->height; ++i)
  {
    uint32_t want;
    std::memcpy(&want, &l->data[i * l->point_step + offset], 4);
    const uint16_t got = uint16_t(img->data[2 * i] | (img->data[2 * i + 1] << 8));
    ASSERT_EQ(got, want) << "pixel " << i;
    labelled += want != 0;
  }
  EXPECT_GT(labelled, 900u);

  // The collision scene: DELETEALL, the table, one solid per object.
  ASSERT_EQ(cs->markers.size(), 2 + a->objects.size());
  EXPECT_EQ(cs->markers[0].action, visualization_msgs::Marker::DELETEALL);
  EXPECT_EQ(cs->markers[1].ns, "table");
  for (std::size_t k = 2; k < cs->markers.size(); ++k) EXPECT_EQ(cs->markers[k].type, visualization_msgs::Marker::CUBE);
  // One TRIANGLE_LIST per object, three points per triangle.
  ASSERT_EQ(mm->markers.size(), 1 + a->objects.size());
  for (std::size_t k = 1; k < mm->markers.size(); ++k)
  {
    EXPECT_EQ(mm->markers[k].type, visualization_msgs::Marker::TRIANGLE_LIST);
    EXPECT_EQ(mm->markers[k].points.size() % 3, 0u);
    EXPECT_GT(mm->markers[k].points.size(), 300u);
  }
}

namespace
{
using Client = actionlib::SimpleActionClient<tabletop_segmentation::FindObjectsAction>;

/// Counts feedback messages; waits (condition variable, timeout) for a number of them.
struct FeedbackCount
{
  std::mutex mutex;
  std::condition_variable cv;
  std::vector<uint32_t> frames_done;
  void add(const tabletop_segmentation::FindObjectsFeedbackConstPtr& fb)
  {
    {
      std::lock_guard<std::mutex> lock(mutex);
      frames_done.push_back(fb->frames_done);
    }
    cv.notify_all();
  }
  bool waitFor(std::size_t n, double timeout)
  {
    std::unique_lock<std::mutex> lock(mutex);
    return cv.wait_for(lock, std::chrono::duration<double>(timeout), [&] { return frames_done.size() >= n; });
  }
};
}  // namespace

TEST(Action, ReturnsReportsFeedbackAndCancels)
{
  ros::NodeHandle nh;
  CloudPublisher pub(nh);
  std::string action;
  ros::NodeHandle("~").param<std::string>("action", action, "/tabletop/segmentation/find_objects");
  Client client(action, false);
  ASSERT_TRUE(client.waitForServer(ros::Duration(30.0)));

  // A given cloud: one feedback, succeeded with the scene's objects.
  {
    FeedbackCount fb;
    tabletop_segmentation::FindObjectsGoal goal;
    goal.cloud = cloudAt(kStamp);
    client.sendGoal(goal, Client::SimpleDoneCallback(), Client::SimpleActiveCallback(),
                    [&](const auto& f) { fb.add(f); });
    ASSERT_TRUE(client.waitForResult(ros::Duration(30.0)));
    EXPECT_EQ(client.getState(), actionlib::SimpleClientGoalState::SUCCEEDED);
    const auto r = client.getResult();
    ASSERT_TRUE(r);
    EXPECT_TRUE(r->success) << r->status;
    EXPECT_EQ(r->result.header.stamp, kStamp);
    checkPrimitives(r->result);
    EXPECT_TRUE(fb.waitFor(1, 5.0));
  }

  // Three clouds from the input: feedback after each (1, 2, 3), then succeeded.
  {
    FeedbackCount fb;
    tabletop_segmentation::FindObjectsGoal goal;
    goal.frames = 3;
    goal.timeout = 10.0;
    client.sendGoal(goal, Client::SimpleDoneCallback(), Client::SimpleActiveCallback(),
                    [&](const auto& f) { fb.add(f); });
    ASSERT_TRUE(pub.waitSubscribers(true, 20.0)) << "the goal did not subscribe the input";
    for (int k = 0; k < 60 && !client.waitForResult(ros::Duration(0.3)); ++k)
      pub.publish(cloudAt(ros::Time(3000 + k, 0)));
    ASSERT_TRUE(client.waitForResult(ros::Duration(10.0)));
    EXPECT_EQ(client.getState(), actionlib::SimpleClientGoalState::SUCCEEDED);
    ASSERT_TRUE(fb.waitFor(3, 5.0));
    EXPECT_EQ(fb.frames_done, (std::vector<uint32_t>{1, 2, 3}));
    const auto r = client.getResult();
    ASSERT_TRUE(r);
    EXPECT_TRUE(r->success) << r->status;
    EXPECT_EQ(r->result.objects.size(), scene().boxes.size());
  }

  // A hundred clouds, cancelled after the first: preempted, with what was found so far.
  {
    FeedbackCount fb;
    tabletop_segmentation::FindObjectsGoal goal;
    goal.frames = 100;
    goal.timeout = 30.0;
    client.sendGoal(goal, Client::SimpleDoneCallback(), Client::SimpleActiveCallback(),
                    [&](const auto& f) { fb.add(f); });
    ASSERT_TRUE(pub.waitSubscribers(true, 20.0));
    for (int k = 0; k < 60 && !fb.waitFor(1, 0.3); ++k) pub.publish(cloudAt(ros::Time(4000 + k, 0)));
    ASSERT_TRUE(fb.waitFor(1, 5.0));
    client.cancelGoal();  // no more clouds come: the cancel must end the wait for the next one
    ASSERT_TRUE(client.waitForResult(ros::Duration(10.0)));
    EXPECT_EQ(client.getState(), actionlib::SimpleClientGoalState::PREEMPTED);
    const auto r = client.getResult();
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, "cancelled");
    EXPECT_EQ(r->result.objects.size(), scene().boxes.size());
  }
  // Nothing waits any more: the input is given up.
  EXPECT_TRUE(pub.waitSubscribers(false, 20.0));
}

// Ids over a generated bag replayed in base_link (launch/replay.launch, the composite moving the
// clouds itself): ~frames results, each object keeping one id over the whole bag.
TEST(Bag, IdsStayInBaseLink)
{
  ros::NodeHandle nh, pnh("~");
  int frames = 0;
  pnh.param("frames", frames, 0);
  ASSERT_GT(frames, 0) << "~frames (the bag's number of clouds) not set";
  std::mutex mutex;
  std::condition_variable cv;
  std::vector<ObjectArray::ConstPtr> results;
  ros::Subscriber sub = nh.subscribe<ObjectArray>("/tabletop/objects", 100,
                                                  [&](const ObjectArray::ConstPtr& m)
                                                  {
                                                    {
                                                      std::lock_guard<std::mutex> lock(mutex);
                                                      results.push_back(m);
                                                    }
                                                    cv.notify_all();
                                                  });
  {
    std::unique_lock<std::mutex> lock(mutex);
    ASSERT_TRUE(cv.wait_for(lock, std::chrono::seconds(180), [&] { return int(results.size()) >= frames; }))
        << results.size() << " of " << frames << " results";
  }
  std::lock_guard<std::mutex> lock(mutex);
  std::set<uint32_t> all;
  std::size_t most = 0;
  for (const auto& r : results)
  {
    EXPECT_EQ(r->header.frame_id, "base_link");
    std::set<uint32_t> here;
    for (const auto& o : r->objects)
    {
      EXPECT_GT(o.id, 0u);
      EXPECT_TRUE(here.insert(o.id).second) << "two objects with id " << o.id;
      all.insert(o.id);
    }
    most = std::max(most, here.size());
  }
  EXPECT_GE(most, 3u);
  // No object ever got a second id: as many ids as objects seen at once.
  EXPECT_EQ(all.size(), most) << "ids given over the bag: " << all.size() << ", most objects in one frame: " << most;
  // Whatever was in the first frame is still there, with the same id and its age, in the last.
  std::map<uint32_t, uint32_t> last_age;
  for (const auto& o : results.back()->objects) last_age[o.id] = o.age;
  for (const auto& o : results.front()->objects)
  {
    if (last_age.count(o.id))
    {
      EXPECT_GT(last_age[o.id], o.age);
    }
  }
  std::printf("%zu results, %zu ids, at most %zu objects in one frame, %zu in the first, %zu in the last\n",
              results.size(), all.size(), most, results.front()->objects.size(), results.back()->objects.size());
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_planning_outputs");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
