// No false clock jumps under several threads (rostest: SyncedInputs subscribes, so it needs a master).
// The clock is wall time and never jumps, so every reset counted here is a false one: a callback
// that read ros::Time::now() and then waited on the lock while another thread recorded a later time.
#include <geometry_msgs/PointStamped.h>
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <future>
#include <mutex>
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

}  // namespace

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_clock_jumps");
  ros::NodeHandle nh;  // starts the node: ros::Time::now() needs it
  return RUN_ALL_TESTS();
}
