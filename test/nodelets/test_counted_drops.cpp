// Counted drops in the chain (counted_drops.test, counted_drops_sim.test): on a machine loaded by
// busy threads (started here, one per core), a 30 Hz stream with a slow frame (a cloud of 1.2
// million points or more) and a burst behind it, through the chain in a manager with 4 worker
// threads. Once every step is idle, at every step: frames in == frames done + frames dropped (each
// counted with its reason in the step's "input queue" diagnostics), the first step got every frame
// sent, each later step every frame the one before it finished, the last step's results are the
// ones received, frames sent == results + drops (the slow frames among them, answered or counted),
// and no clock-jump reset is reported (the clock did not jump). ~sim_time: this node publishes
// /clock (the .test sets /use_sim_time).
#include <diagnostic_msgs/DiagnosticArray.h>
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Clock.h>
#include <rosgraph_msgs/Log.h>
#include <tabletop_segmentation/ObjectArray.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "../fuzz/cloud_mutator.h"

namespace
{

const std::vector<std::string> kSteps = {"voxel_grid", "crop", "normals", "plane", "hull", "prism", "clusters"};

struct QueueCounts
{
  uint64_t in = 0, done = 0, dropped = 0, stopped = 0, waiting = 0, busy = 0;
  bool operator==(const QueueCounts& o) const
  {
    return in == o.in && done == o.done && dropped == o.dropped && stopped == o.stopped && waiting == o.waiting &&
           busy == o.busy;
  }
};

struct Observer
{
  std::mutex mutex;
  std::condition_variable cv;
  std::set<ros::Time> results;
  uint64_t result_count = 0;
  std::map<std::string, QueueCounts> queues;  // step -> latest
  uint64_t diagnostics_rounds = 0;
  std::vector<std::string> clock_warnings;
  ros::Subscriber objects, diagnostics, rosout;

  explicit Observer(ros::NodeHandle& nh, const std::string& prefix)
  {
    objects =
        nh.subscribe<tabletop_segmentation::ObjectArray>(prefix + "/objects", 1000,
                                                         [this](const tabletop_segmentation::ObjectArray::ConstPtr& m)
                                                         {
                                                           std::lock_guard<std::mutex> lock(mutex);
                                                           results.insert(m->header.stamp);
                                                           ++result_count;
                                                           cv.notify_all();
                                                         });
    diagnostics = nh.subscribe<diagnostic_msgs::DiagnosticArray>(
        "/diagnostics", 1000,
        [this, prefix](const diagnostic_msgs::DiagnosticArray::ConstPtr& a)
        {
          std::lock_guard<std::mutex> lock(mutex);
          // diagnostic_updater names a status "<node name without its leading slash>: <task>".
          const std::string ns = prefix.substr(prefix.rfind('/', 0) == 0 ? 1 : 0);
          for (const auto& s : a->status)
            for (const auto& step : kSteps)
              if (s.name == ns + "/" + step + ": input queue")
              {
                QueueCounts c;
                for (const auto& kv : s.values)
                {
                  const uint64_t v = std::stoull(kv.value);
                  if (kv.key == "frames in") c.in = v;
                  if (kv.key == "frames done") c.done = v;
                  if (kv.key.rfind("frames dropped (queue", 0) == 0 || kv.key == "frames dropped (superseded)")
                    c.dropped = v;
                  if (kv.key == "frames dropped (stopping)") c.stopped = v;
                  if (kv.key == "frames waiting") c.waiting = v;
                  if (kv.key == "frame in hand") c.busy = v;
                }
                queues[step] = c;
                ++diagnostics_rounds;
              }
          cv.notify_all();
        });
    rosout = nh.subscribe<rosgraph_msgs::Log>("/rosout", 1000,
                                              [this](const rosgraph_msgs::Log::ConstPtr& m)
                                              {
                                                std::lock_guard<std::mutex> lock(mutex);
                                                if (m->msg.find("clock jumped") != std::string::npos)
                                                  clock_warnings.push_back(m->name + ": " + m->msg);
                                              });
  }
};

}  // namespace

TEST(CountedDrops, EveryFrameAnsweredOrCounted)
{
  ros::NodeHandle nh, pnh("~");
  bool sim_time = false;
  std::string prefix = "/chain";
  pnh.param("sim_time", sim_time, false);
  pnh.param<std::string>("prefix", prefix, prefix);
  const auto seeds = tabletop::fuzz::makeCloudSeeds(18);
  sensor_msgs::PointCloud2 normal = seeds.clouds[0], slow = seeds.huge;
  normal.header.frame_id = slow.header.frame_id = "camera_rgb_optical_frame";

  Observer obs(nh, prefix);
  // Waits on the publisher's connection events, not by polling.
  std::mutex connect_mutex;
  std::condition_variable connected;
  ros::Publisher pub = nh.advertise<sensor_msgs::PointCloud2>(
      "/drops/points", 200,
      [&](const ros::SingleSubscriberPublisher&)
      {
        std::lock_guard<std::mutex> lock(connect_mutex);
        connected.notify_all();
      },
      ros::SubscriberStatusCallback());
  ros::Publisher clock = nh.advertise<rosgraph_msgs::Clock>("/clock", 10);
  const ros::Time origin(1700000000, 0);
  auto tick = [&](const ros::Time& t)
  {
    if (!sim_time) return;
    rosgraph_msgs::Clock c;
    c.clock = t;
    clock.publish(c);
  };
  tick(origin);
  {
    std::unique_lock<std::mutex> lock(connect_mutex);
    connected.wait_for(lock, std::chrono::seconds(30), [&] { return pub.getNumSubscribers() > 0; });
  }
  ASSERT_GT(pub.getNumSubscribers(), 0u);

  // The busy threads: one per core (at least two), spinning until the steps are idle again.
  std::atomic<bool> busy{true};
  std::vector<std::thread> spinners;
  const unsigned cores = std::max(2u, std::thread::hardware_concurrency());
  for (unsigned i = 0; i < cores; ++i)
    spinners.emplace_back(
        [&busy]
        {
          volatile uint64_t x = 0;
          while (busy.load(std::memory_order_relaxed)) x = x + 1;
        });

  // Warm-up: frames until the chain answers one (all counted as sent).
  uint64_t sent = 0;
  ros::Time t = origin;
  bool warm = false;
  for (int i = 0; i < 60 && !warm; ++i)
  {
    t = origin + ros::Duration(0.5 * i);
    tick(t);
    sensor_msgs::PointCloud2 c = normal;
    c.header.stamp = t;
    pub.publish(c);
    ++sent;
    std::unique_lock<std::mutex> lock(obs.mutex);
    warm = obs.cv.wait_for(lock, std::chrono::milliseconds(500), [&] { return obs.results.count(t) > 0; });
  }
  ASSERT_TRUE(warm) << "the chain never answered";
  // Idle: two diagnostics rounds in a row with the same counts, nothing waiting or in hand, the
  // first step having taken `first_in` frames. Returns the counts (also when not idle in time: the
  // checks then say where).
  auto waitIdle = [&](uint64_t first_in, const ros::Time& clock_at)
  {
    std::map<std::string, QueueCounts> previous;
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    std::unique_lock<std::mutex> lock(obs.mutex);
    for (;;)
    {
      const uint64_t round = obs.diagnostics_rounds;
      if (!obs.cv.wait_until(lock, until, [&] { return obs.diagnostics_rounds >= round + kSteps.size(); }))
        return obs.queues;
      bool idle = obs.queues.size() == kSteps.size();
      for (const auto& [step, c] : obs.queues) idle = idle && c.waiting == 0 && c.busy == 0;
      if (idle && obs.queues == previous && obs.queues.at(kSteps.front()).in == first_in) return obs.queues;
      previous = obs.queues;
      // Sim time: keep the clock going while the steps catch up (the stamps stay as sent).
      lock.unlock();
      tick(clock_at);
      lock.lock();
    }
  };
  // The counts once the warm-up is through: frames that came while the chain was still being loaded
  // (published by a step before the next one subscribed) are not the stream's.
  const std::map<std::string, QueueCounts> before = waitIdle(sent, t);
  ASSERT_EQ(before.size(), kSteps.size()) << "no input queue diagnostics from every step";
  uint64_t results_before = 0;
  {
    std::lock_guard<std::mutex> lock(obs.mutex);
    results_before = obs.result_count;
  }
  const uint64_t warm_up = sent;

  // The stream: 30 Hz frames with a slow frame, the ten frames after it sent at once (a burst as
  // when a driver's frames queued behind a stall come out together): the first step, busy with the
  // slow frame and with its input queue of 1 (the .test files), supersedes frames of the burst.
  // Whether it is still busy when the burst arrives depends on the machine (its cores, its load), so
  // when an episode dropped nothing, the next one's slow frame is twice as large (1.2, 2.4, 4.8
  // million points): the drop path is exercised on any machine, and every frame of every episode
  // is in the counts.
  uint64_t drops_seen = 0;
  auto droppedSoFar = [&](const std::map<std::string, QueueCounts>& q)
  {
    uint64_t d = 0;
    for (const auto& kv : q) d += kv.second.dropped;
    return d;
  };
  const uint64_t dropped_before = droppedSoFar(before);
  std::set<ros::Time> slow_stamps;
  std::map<std::string, QueueCounts> final_counts;
  ros::Time next = t + ros::Duration(1.0);
  ros::WallRate rate(30.0);
  sensor_msgs::PointCloud2 slow_k = slow;
  for (int episode = 0; episode < 3 && drops_seen == 0; ++episode)
  {
    if (episode > 0)
    {  // twice the rows: the same points once more, a valid organized cloud
      slow_k.data.insert(slow_k.data.end(), slow_k.data.begin(), slow_k.data.end());
      slow_k.height *= 2;
    }
    for (int i = 0; i < 50; ++i)
    {
      const ros::Time stamp = next;
      next += ros::Duration(1.0 / 30.0);
      tick(stamp);
      sensor_msgs::PointCloud2 c = i == 20 ? slow_k : normal;
      c.header.stamp = stamp;
      if (i == 20) slow_stamps.insert(stamp);
      pub.publish(c);
      ++sent;
      if (i < 20 || i > 30) rate.sleep();
    }
    final_counts = waitIdle(sent, next + ros::Duration(5.0));
    if (final_counts.size() != kSteps.size()) break;
    drops_seen = droppedSoFar(final_counts) - dropped_before;
    std::printf("episode %d: slow frame of %u points, %llu frames dropped so far\n", episode,
                slow_k.width * slow_k.height, static_cast<unsigned long long>(drops_seen));
  }
  busy = false;
  for (auto& s : spinners) s.join();
  ASSERT_EQ(final_counts.size(), kSteps.size()) << "no input queue diagnostics from every step";

  std::lock_guard<std::mutex> lock(obs.mutex);
  // What the stream did at each step: the counts since the warm-up.
  auto delta = [&](const std::string& step)
  {
    QueueCounts d = final_counts.at(step);
    const QueueCounts& b = before.at(step);
    d.in -= b.in, d.done -= b.done, d.dropped -= b.dropped, d.stopped -= b.stopped;
    return d;
  };
  const uint64_t stream = sent - warm_up, results = obs.result_count - results_before;
  uint64_t drops = 0;
  for (std::size_t k = 0; k < kSteps.size(); ++k)
  {
    const QueueCounts c = delta(kSteps[k]);
    SCOPED_TRACE(kSteps[k]);
    EXPECT_EQ(c.in, c.done + c.dropped + c.stopped);
    EXPECT_EQ(c.stopped, 0u);
    if (k == 0)
      EXPECT_EQ(c.in, stream) << "frames lost before the first step's queue";
    else
      EXPECT_EQ(c.in, delta(kSteps[k - 1]).done) << "frames lost between " << kSteps[k - 1] << " and " << kSteps[k];
    drops += c.dropped;
  }
  EXPECT_EQ(results, delta(kSteps.back()).done) << "results lost after the last step";
  EXPECT_EQ(obs.result_count, obs.results.size()) << "a frame answered twice";
  EXPECT_EQ(stream, results + drops);
  // The slow frame is answered or counted like any other: a later step whose queue overflows while
  // it waits there drops it (the oldest) like the frames behind it.
  for (const ros::Time& st : slow_stamps)
    std::printf("a slow frame was %s\n", obs.results.count(st) ? "answered" : "dropped (counted)");
  EXPECT_GT(drops, 0u) << "nothing was dropped: the slow frame did not hold the chain up (no test of the counts)";
  EXPECT_TRUE(obs.clock_warnings.empty()) << obs.clock_warnings.front();
  std::printf("stream %llu frames, results %llu, counted drops %llu\n", static_cast<unsigned long long>(stream),
              static_cast<unsigned long long>(results), static_cast<unsigned long long>(drops));
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_counted_drops");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  const int rc = RUN_ALL_TESTS();
  ros::shutdown();
  return rc;
}
