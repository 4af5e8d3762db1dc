// No false clock jumps under several threads (rostest: SyncedInputs subscribes, so it needs a master).
// The clock is wall time and never jumps, so every reset counted here is a false one: a callback
// that read ros::Time::now() and then waited on the lock while another thread recorded a later time.
#include <geometry_msgs/PointStamped.h>
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <tf2_msgs/TFMessage.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <future>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "nodelets/stage_nodelet.h"
#include "nodelets/transform_gate.h"

namespace
{

/// What the tests wait on instead of polling: a condition re-checked on every event (a subscriber
/// connected, a set delivered), with a timeout.
struct Events
{
  std::mutex mutex;
  std::condition_variable cv;
  void notify()
  {
    std::lock_guard<std::mutex> lock(mutex);  // (a waiter checks between its test and its wait)
    cv.notify_all();
  }
  template <class Pred>
  bool waitFor(Pred pred, double seconds)
  {
    std::unique_lock<std::mutex> lock(mutex);
    return cv.wait_for(lock, std::chrono::duration<double>(seconds), pred);
  }
};

/// A publisher that notifies `events` when a subscriber connects.
template <class M>
ros::Publisher advertiseNotifying(ros::NodeHandle& nh, const std::string& topic, Events& events)
{
  return nh.advertise<M>(
      topic, 1000, [&events](const ros::SingleSubscriberPublisher&) { events.notify(); },
      ros::SubscriberStatusCallback());
}

/// Stops a spinner when it goes out of scope: declared after the gate, it stops the answers before
/// the gate and what they write to are destroyed, also when an ASSERT leaves the test early.
struct StopOnExit
{
  explicit StopOnExit(ros::AsyncSpinner& s) : spinner(s) {}
  ~StopOnExit() { spinner.stop(); }
  ros::AsyncSpinner& spinner;
};

/// A cloud of one point at the origin of `frame`, for the gate.
tabletop::CloudMessageConstPtr onePoint(const ros::Time& stamp, const std::string& frame)
{
  auto cloud = boost::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  cloud->push_back(pcl::PointXYZ(0.f, 0.f, 0.f));
  std_msgs::Header header;
  header.stamp = stamp;
  header.frame_id = frame;
  return tabletop::makeCloudMessage<pcl::PointXYZ>(header, tabletop::CloudConstPtr<pcl::PointXYZ>(cloud));
}

TEST(ClockJumps, TransformGateSeesNoJumpUnderContention)
{
  tabletop::TransformGate gate;  // no init(): checkClock() alone, as apply() and the tf callbacks call it
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back(
        [&gate]
        {
          for (int i = 0; i < 200000; ++i) gate.checkClock();
        });
  for (auto& th : threads) th.join();
  EXPECT_EQ(gate.resetCount(), 0u);
}

TEST(ClockJumps, SyncedInputsSeeNoJumpUnderContention)
{
  using M = geometry_msgs::PointStamped;
  ros::NodeHandle nh("~");
  tabletop::SyncedInputs3<M, M, M> sync;
  std::atomic<int> sets{0};
  Events events;
  // The synchronised callback runs under the inputs' lock: a slow frame (3 ms of work) keeps the
  // other inputs' callbacks waiting on it, as a stage's processing does.
  sync.start(nh, "a", "b", "c", 1000, false,  // queues deep enough for the whole burst
             [&](const M::ConstPtr&, const M::ConstPtr&, const M::ConstPtr&)
             {
               std::this_thread::sleep_for(std::chrono::milliseconds(3));
               ++sets;
               events.notify();
             });
  ros::AsyncSpinner spinner(4);
  spinner.start();
  std::vector<ros::Publisher> pubs = {advertiseNotifying<M>(nh, "a", events), advertiseNotifying<M>(nh, "b", events),
                                      advertiseNotifying<M>(nh, "c", events)};
  ASSERT_TRUE(events.waitFor(
      [&] {
        return std::all_of(pubs.begin(), pubs.end(), [](const ros::Publisher& p) { return p.getNumSubscribers() > 0; });
      },
      10.0));
  // The whole burst at once, faster than the callback: the messages queue up on the four threads.
  const int frames = 300;
  for (int f = 0; f < frames; ++f)
  {
    M m;
    m.header.stamp = ros::Time(1000 + f, 0);
    m.header.frame_id = "x";
    for (auto& p : pubs) p.publish(m);
  }
  events.waitFor([&] { return sets.load() >= frames; }, 30.0);
  spinner.stop();
  EXPECT_EQ(sync.resetCount(), 0u);
  EXPECT_EQ(sets.load(), frames);
}

// The synchronised callback (a stage's frame) runs under the inputs' lock; the diagnostics task must
// not wait for it (before, report() took that lock and the diagnostics thread blocked on a slow frame).
TEST(Diagnostics, SyncedInputsReportDoesNotWaitOnAFrame)
{
  using M = geometry_msgs::PointStamped;
  ros::NodeHandle nh("~diag");
  tabletop::SyncedInputs2<M, M> sync;
  std::promise<void> entered, release;
  std::shared_future<void> released = release.get_future().share();
  std::atomic<bool> first{true};
  sync.start(nh, "a", "b", 10, false,
             [&](const M::ConstPtr&, const M::ConstPtr&)
             {
               if (first.exchange(false))
               {
                 entered.set_value();
                 released.wait();  // a frame that takes as long as the test wants
               }
             });
  ros::AsyncSpinner spinner(2);
  spinner.start();
  Events events;
  ros::Publisher a = advertiseNotifying<M>(nh, "a", events), b = advertiseNotifying<M>(nh, "b", events);
  ASSERT_TRUE(events.waitFor([&] { return a.getNumSubscribers() > 0 && b.getNumSubscribers() > 0; }, 10.0));
  M m;
  m.header.stamp = ros::Time(5, 0);
  a.publish(m);
  b.publish(m);
  ASSERT_EQ(entered.get_future().wait_for(std::chrono::seconds(10)), std::future_status::ready);
  auto report = std::async(std::launch::async,
                           [&]
                           {
                             diagnostic_updater::DiagnosticStatusWrapper stat;
                             sync.report(stat);
                             return stat.values.size();
                           });
  const bool answered = report.wait_for(std::chrono::seconds(2)) == std::future_status::ready;
  release.set_value();
  EXPECT_TRUE(answered) << "the diagnostics task waited on the frame";
  EXPECT_GE(report.get(), 4u);
  spinner.stop();
}

// The gate's wait: frames are answered in the order they came whatever order their transforms come
// in, each one exactly once, with the cloud in the target frame or null (dropped and counted) when no
// transform came within ~tf_timeout.
TEST(TransformGate, AnswersEveryFrameOnceAndInOrder)
{
  ros::NodeHandle nh("~gate");
  // What the answers write to lives longer than the gate, and the spinner stops before the gate
  // goes, on every way out of the test (a failed ASSERT too).
  Events events;
  std::mutex mutex;
  std::vector<std::pair<ros::Time, tabletop::CloudMessageConstPtr>> answers;
  ros::AsyncSpinner spinner(2);  // the gate's timers and answers run on this node handle's queue
  ros::Publisher tf_pub = advertiseNotifying<tf2_msgs::TFMessage>(nh, "/tf", events);
  tabletop::TransformGate gate;
  StopOnExit stop(spinner);
  spinner.start();
  // A wait long enough for a transform published just after its frame to arrive on a loaded machine
  // (the frames without one are answered after it, in order).
  gate.init(nh, "test_gate", "base", 2.0);
  ASSERT_TRUE(events.waitFor([&] { return tf_pub.getNumSubscribers() > 0; }, 10.0)) << "the gate's listener";

  const ros::Time t0 = ros::Time::now();
  auto stamp = [&](int i) { return t0 + ros::Duration(0.1 * i); };
  auto publishTf = [&](int i)
  {
    tf2_msgs::TFMessage m;
    geometry_msgs::TransformStamped t;
    t.header.stamp = stamp(i);
    t.header.frame_id = "base";
    t.child_frame_id = "cam";
    t.transform.translation.x = 1.0 + i;  // a different transform per frame: which one was used shows
    t.transform.rotation.w = 1.0;
    m.transforms.push_back(t);
    tf_pub.publish(m);
  };
  auto give = [&](int i, const std::string& frame)
  {
    gate.apply(onePoint(stamp(i), frame), tabletop::LayoutRequest(),
               [&, s = stamp(i)](const tabletop::CloudMessageConstPtr& out)
               {
                 {
                   std::lock_guard<std::mutex> lock(mutex);
                   answers.emplace_back(s, out);
                 }
                 events.notify();
               });
  };
  // Frames 0..2 wait; 2's transform comes before 0's; 1 is in a frame tf never hears of; 3's
  // transform comes before the frame; 4's never comes.
  give(0, "cam");
  give(1, "nowhere");
  give(2, "cam");
  publishTf(2);
  publishTf(0);
  publishTf(3);
  give(3, "cam");
  give(4, "cam");
  const bool all = events.waitFor(
      [&]
      {
        std::lock_guard<std::mutex> lock(mutex);
        return answers.size() >= 5;
      },
      20.0);
  std::lock_guard<std::mutex> lock(mutex);
  ASSERT_TRUE(all) << answers.size() << " answers";
  ASSERT_EQ(answers.size(), 5u);
  const std::vector<bool> transformed{true, false, true, true, false};
  for (int i = 0; i < 5; ++i)
  {
    SCOPED_TRACE("frame " + std::to_string(i));
    EXPECT_EQ(answers[std::size_t(i)].first, stamp(i)) << "answered out of order";
    const auto& out = answers[std::size_t(i)].second;
    ASSERT_EQ(bool(out), transformed[std::size_t(i)]);
    if (!out) continue;
    EXPECT_EQ(out->header.frame_id, "base");
    const auto* cloud = std::get_if<tabletop::CloudConstPtr<pcl::PointXYZ>>(&out->cloud);
    ASSERT_TRUE(cloud && *cloud && (*cloud)->size() == 1u);
    EXPECT_FLOAT_EQ((**cloud)[0].x, float(1.0 + i)) << "another frame's transform";
  }
  EXPECT_EQ(gate.transformedCount(), 3u);
  EXPECT_EQ(gate.droppedCount(), 2u);
  // `stop` ends the spinner after `lock` is released (a stop() here would join its threads while
  // this test holds the lock their answers take).
}

// The gate's answers go out on a queue that several threads serve (a manager's worker threads):
// still in the order the frames came, each once, while the transforms come in shuffled order and
// every answer takes a while (before, two delivery passes on two threads could each pop a frame and
// the second answer out first).
TEST(TransformGate, AnswersInOrderOnSeveralQueueThreads)
{
  ros::NodeHandle nh("~gate_threads");
  Events events;
  std::mutex mutex;
  std::vector<ros::Time> answers;
  ros::AsyncSpinner spinner(4);
  ros::Publisher tf_pub = advertiseNotifying<tf2_msgs::TFMessage>(nh, "/tf", events);
  tabletop::TransformGate gate;
  StopOnExit stop(spinner);
  spinner.start();
  gate.init(nh, "test_gate_threads", "base2", 5.0);
  ASSERT_TRUE(events.waitFor([&] { return tf_pub.getNumSubscribers() > 0; }, 10.0)) << "the gate's listener";
  const ros::Time t0 = ros::Time::now();
  constexpr int kFrames = 400;
  auto stamp = [&](int i) { return t0 + ros::Duration(0.001 * i); };
  for (int i = 0; i < kFrames; ++i)
  {
    // A frame each: only its own transform resolves it.
    gate.apply(onePoint(stamp(i), "cam2_" + std::to_string(i)), tabletop::LayoutRequest(),
               [&, s = stamp(i), slow = i % 2 == 0](const tabletop::CloudMessageConstPtr& out)
               {
                 // Every other answer is slow: one answered after it on another thread would overtake it.
                 if (slow) std::this_thread::sleep_for(std::chrono::microseconds(1000));
                 {
                   std::lock_guard<std::mutex> lock(mutex);
                   answers.push_back(out ? s : ros::Time());
                 }
                 events.notify();
               });
  }
  // Every frame's transform, in shuffled batches: answers become ready out of order, on tf2's
  // thread, while the queue's threads deliver the ones before.
  std::vector<int> order(kFrames);
  for (int i = 0; i < kFrames; ++i) order[std::size_t(i)] = i;
  std::mt19937 rng(3);
  std::shuffle(order.begin(), order.end(), rng);
  for (int k = 0; k < kFrames; k += 8)
  {
    tf2_msgs::TFMessage m;
    for (int j = k; j < k + 8 && j < kFrames; ++j)
    {
      geometry_msgs::TransformStamped t;
      t.header.stamp = stamp(order[std::size_t(j)]);
      t.header.frame_id = "base2";
      t.child_frame_id = "cam2_" + std::to_string(order[std::size_t(j)]);
      t.transform.rotation.w = 1.0;
      m.transforms.push_back(t);
    }
    tf_pub.publish(m);
    std::this_thread::sleep_for(std::chrono::microseconds(2000));  // while the answers before go out
  }
  const bool all = events.waitFor(
      [&]
      {
        std::lock_guard<std::mutex> lock(mutex);
        return answers.size() >= std::size_t(kFrames);
      },
      60.0);
  spinner.stop();
  std::lock_guard<std::mutex> lock(mutex);
  ASSERT_TRUE(all) << answers.size() << " answers";
  ASSERT_EQ(answers.size(), std::size_t(kFrames));
  for (int i = 0; i < kFrames; ++i) ASSERT_EQ(answers[std::size_t(i)], stamp(i)) << "answer " << i;
}

}  // namespace

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_clock_jumps");
  ros::NodeHandle nh;  // starts the node: ros::Time::now() needs it
  return RUN_ALL_TESTS();
}
