// The frame still on its way when the clock jumps back (the last one of a looping bag) is transformed
// with the old time line's transform, although the jump cleared the tf buffer; the new time line's
// frames get theirs; a frame of the old time line with no transform, or one that comes after the
// old time line's window closed, is dropped and counted (rostest with use_sim_time: the test drives
// /clock itself, so the race that loses that frame under load happens every time here).
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Clock.h>
#include <tf2_msgs/TFMessage.h>

#include <boost/make_shared.hpp>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "nodelets/transform_gate.h"

namespace
{

bool waitUntil(const std::function<bool()>& pred, double seconds)
{
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!pred())
  {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

geometry_msgs::TransformStamped transform(const std::string& parent, const std::string& child, double stamp, double x)
{
  geometry_msgs::TransformStamped t;
  t.header.stamp = ros::Time(stamp);
  t.header.frame_id = parent;
  t.child_frame_id = child;
  t.transform.translation.x = x;
  t.transform.rotation.w = 1.0;
  return t;
}

class TfClockJump : public testing::Test
{
protected:
  void SetUp() override
  {
    ASSERT_TRUE(ros::Time::isSimTime()) << "the launch file sets /use_sim_time";
    spinner_.start();
    clock_pub_ = nh_.advertise<rosgraph_msgs::Clock>("/clock", 10);
    tf_pub_ = nh_.advertise<tf2_msgs::TFMessage>("/tf", 100);
    static_pub_ = nh_.advertise<tf2_msgs::TFMessage>("/tf_static", 10, true);
    setClock(100.0);
    gate_.init(gate_nh_, "test_gate", "base", 0.3, 2.0);
    ASSERT_TRUE(waitUntil([&] { return tf_pub_.getNumSubscribers() > 0 && static_pub_.getNumSubscribers() > 0; }, 10.0))
        << "the gate's listener";
  }
  void TearDown() override { spinner_.stop(); }

  void setClock(double t)
  {
    rosgraph_msgs::Clock c;
    c.clock = ros::Time(t);
    ASSERT_TRUE(waitUntil(
        [&]
        {
          clock_pub_.publish(c);
          return ros::Time::now() == ros::Time(t);
        },
        10.0))
        << "this process's clock to " << t;
  }
  void publishTf(const geometry_msgs::TransformStamped& t)
  {
    tf2_msgs::TFMessage m;
    m.transforms.push_back(t);
    tf_pub_.publish(m);
  }
  void publishStatic()
  {
    tf2_msgs::TFMessage m;
    m.transforms.push_back(transform("cam", "optical", 0.0, 0.5));
    static_pub_.publish(m);
  }
  bool canTransform(double stamp)
  {
    const tf2::BufferCore& core = gate_.listener()->buffer;
    return core.canTransform("base", "optical", ros::Time(stamp));
  }
  // The cloud of one point at the origin of `optical` at `stamp`, through the gate: its x in base, or
  // nothing when the gate dropped it.
  std::optional<float> give(double stamp)
  {
    auto cloud = boost::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    cloud->push_back(pcl::PointXYZ(0.f, 0.f, 0.f));
    std_msgs::Header header;
    header.stamp = ros::Time(stamp);
    header.frame_id = "optical";
    std::mutex mutex;
    std::condition_variable cv;
    bool answered = false;
    std::optional<float> x;
    gate_.apply(tabletop::makeCloudMessage<pcl::PointXYZ>(header, tabletop::CloudConstPtr<pcl::PointXYZ>(cloud)),
                tabletop::LayoutRequest(),
                [&](const tabletop::CloudMessageConstPtr& out)
                {
                  std::lock_guard<std::mutex> lock(mutex);
                  if (out)
                  {
                    const auto* c = std::get_if<tabletop::CloudConstPtr<pcl::PointXYZ>>(&out->cloud);
                    if (c && *c && (*c)->size() == 1u) x = (**c)[0].x;
                  }
                  answered = true;
                  cv.notify_all();
                });
    std::unique_lock<std::mutex> lock(mutex);
    EXPECT_TRUE(cv.wait_for(lock, std::chrono::seconds(10), [&] { return answered; })) << "no answer at " << stamp;
    return x;
  }

  ros::NodeHandle nh_, gate_nh_{"~gate"};
  ros::AsyncSpinner spinner_{2};  // the gate's timers and answers run on the global queue
  ros::Publisher clock_pub_, tf_pub_, static_pub_;
  tabletop::TransformGate gate_;
};

TEST_F(TfClockJump, FrameInFlightAtAJumpBackKeepsItsTransform)
{
  // The old time line: a static cam -> optical, and base -> cam moving along x.
  publishStatic();
  for (double t : {99.0, 99.5, 100.0}) publishTf(transform("base", "cam", t, t - 90.0));
  ASSERT_TRUE(waitUntil([&] { return canTransform(100.0); }, 10.0));
  EXPECT_EQ(give(99.5), std::optional<float>(10.0f));
  // The clock jumps back by 4 s, and the next loop's /tf_static comes with it: the listener clears
  // its buffer (what tf2_ros's listener does too).
  setClock(96.0);
  publishStatic();
  ASSERT_TRUE(waitUntil([&] { return gate_.listener()->clears() == 1u; }, 10.0)) << "the listener saw no jump";
  EXPECT_FALSE(canTransform(100.0)) << "the buffer was not cleared";
  const tf2::BufferCore& core = gate_.listener()->buffer;
  EXPECT_TRUE(core.canTransform("cam", "optical", ros::Time(0))) << "the static transforms survive the clear";

  // The frames still on their way get the old time line's transforms (interpolated too).
  EXPECT_EQ(give(100.0), std::optional<float>(10.5f));
  EXPECT_EQ(give(99.25), std::optional<float>(9.75f));
  // A transform of the old time line that comes after the jump is kept with the old ones.
  publishTf(transform("base", "cam", 100.2, 10.2));
  geometry_msgs::TransformStamped late;
  ASSERT_TRUE(
      waitUntil([&] { return gate_.listener()->lookupOldTimeLine("base", "optical", ros::Time(100.2), late); }, 10.0));
  EXPECT_EQ(give(100.2), std::optional<float>(10.7f));
  // No transform that late in the old time line: dropped.
  EXPECT_EQ(give(103.0), std::nullopt);
  const uint64_t old_lookups = gate_.listener()->oldTimeLineLookups();
  EXPECT_GE(old_lookups, 3u);

  // The new time line: its transforms are taken (not refused as older than the old ones).
  publishTf(transform("base", "cam", 96.0, -4.0));
  publishTf(transform("base", "cam", 96.5, -3.5));
  ASSERT_TRUE(waitUntil([&] { return canTransform(96.5); }, 10.0)) << "the new time line's transforms";
  EXPECT_EQ(give(96.5), std::optional<float>(-3.0f));
  EXPECT_EQ(gate_.listener()->oldTimeLineLookups(), old_lookups) << "a new frame looked up in the old time line";
  // A new-line frame past the new line's latest transform waits for its own (none comes: dropped
  // at ~tf_timeout). Had the late old-line transform gone into the buffer, as tf2_ros's listener
  // does after its clear, tf2 would answer it at once, interpolating towards 100.2 s (x = -2.26).
  EXPECT_EQ(give(96.7), std::nullopt);

  // Once the old time line's 2 s (wall) are over, its frames are dropped.
  std::this_thread::sleep_for(std::chrono::milliseconds(2300));
  EXPECT_EQ(give(100.0), std::nullopt);
  EXPECT_EQ(gate_.transformedCount(), 5u);
  EXPECT_EQ(gate_.droppedCount(), 3u);
  EXPECT_EQ(gate_.resetCount(), 1u);
}

}  // namespace

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_tf_clock_jump");
  ros::NodeHandle nh;  // starts the node: the sim clock needs it
  return RUN_ALL_TESTS();
}
