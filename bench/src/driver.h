/**
 * \file driver.h
 * \brief ROS benchmark driver: publishes the same scenes (sensor_msgs/PointCloud2, XYZRGB, 640x480)
 * to a nodelet manager, records when each frame's result comes back, and reads the manager's CPU
 * time (/proc/<pid>/stat utime+stime, all threads) and peak RSS (VmHWM) around the measured frames.
 *
 * Two ways to feed (bench/run --feed):
 *   tcp      tabletop_bench_driver (bench_driver.cpp), a process of its own, as a rosbag replay or a
 *            camera driver in another process: every frame crosses loopback TCP, and the driver's
 *            own work (serializing 9.8 MB a frame) is not counted.
 *   manager  tabletop_bench/Feeder (feeder_nodelet.cpp), loaded into the manager measured, as a
 *            camera driver nodelet in the pipeline's manager (openni2_launch's layout): frames are
 *            handed over in process; the feeder's work (its publish(), its result callbacks) is
 *            counted with the system's, and its scenes' memory is reported (feeder_kb) so the
 *            system's peak RSS can be told apart.
 *
 * Systems (what the result is):
 *   ours     tabletop_segmentation/ObjectArray on --result (one per frame, header = input header);
 *            the chain of stage nodelets and the composite nodelet both publish it.
 *   pcl_ros  sensor_msgs/PointCloud2 on --result: pcl_ros's EuclideanClusterExtraction publishes one
 *            cloud per cluster, the i-th stamped input stamp + i ms; a frame is done at its last cluster
 *            (a frame without any cluster gives no message and counts as dropped). The table axis
 *            for SACSegmentationFromNormals is published on --axis before each frame (pcl_msgs/
 *            ModelCoefficients), estimated per scene by our core (untimed).
 *
 * Stamps are whole microseconds (pcl_ros rounds to microseconds) whose last three digits are the
 * frame number modulo 1000, so a result stamp (+ i ms) names its frame without ambiguity.
 * Latency = arrival of the (last) result message - the wall time the frame was published.
 *
 * Modes: --rate HZ publishes at a fixed rate (frames that get no result within --timeout after the
 * run count as dropped); --rate 0 is closed loop (the next frame is published as soon as the
 * previous one's result arrived, or after --timeout, then counted dropped) = as fast as it keeps up.
 */
#pragma once

#include <malloc.h>
#include <pcl/PCLPointCloud2.h>
#include <pcl/common/io.h>
#include <pcl/conversions.h>
#include <pcl_conversions/pcl_conversions.h>
#include <pcl_msgs/ModelCoefficients.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/UInt32.h>
#include <tabletop_segmentation/ObjectArray.h>
#include <tabletop_segmentation/pipeline.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "bench_common.h"
#include "tools/cloud_io.h"

namespace tabletop
{
namespace bench
{

const char* const kUsage =
    "Usage: tabletop_bench_driver --system ours|pcl_ros --scenes LIST --manager-pid PID [options]\n"
    "  --input TOPIC       where the clouds go (default /bench/input)\n"
    "  --result TOPIC      where results come from (default /tabletop/objects)\n"
    "  --axis TOPIC        pcl_ros: table axis topic (default /bench_pcl/plane/axis)\n"
    "  --rate HZ           rate of the fixed-rate phase (default 30)\n"
    "  --rate-frames N     frames of the fixed-rate phase, 0 = none (default 300)\n"
    "  --max-frames N      frames of the closed-loop phase (as fast as it keeps up), 0 = none (default 300)\n"
    "  --warmup N          results to wait for before measuring (default 10)\n"
    "  --timeout S         seconds a frame may take before it counts as dropped (default 2)\n"
    "  --frames-out P      per-frame records of phase X (rate, max) in P_X.csv: frame,scene,latency_ms,objects,sent_s\n"
    "  --rss-out P         RSS samples of the manager in P_X.csv, every --rss-every frames (default 100)\n"
    "  --frame-id ID       header frame_id (default camera_rgb_optical_frame)\n"
    "Interleaved (two systems, frame by frame, closed loop; the phases above are then not run):\n"
    "  --pair-input TOPIC --pair-result TOPIC --pair-pid PID   the second system (same kind as --system)\n"
    "  --pair-frames N     frames each system gets (default 200): in turns of --pair-run frames (default 5),\n"
    "                      the first system's turn, then the second's with the same scenes, and so on\n"
    "  --pair-names A,B    the systems' names in the summary (default a,b)\n"
    "  --pair-block N      frames per block for the per-block CPU ratio (default 25)\n"
    "Interleaved in turns between two feeders (bench/run --feed manager: a feeder nodelet in each system's\n"
    "manager; the phases above are then not run):\n"
    "  --turn-topic PREFIX each feeder says on PREFIX/<id> (latched) how many turns it has done\n"
    "  --turn-id 0|1       0 takes the first turn; --turn-name NAME (the system's name in the summary)\n"
    "  --turn-frames N, --turn-run N, --turn-block N   as --pair-frames, --pair-run, --pair-block\n";

struct Options
{
  std::string system, scenes, input = "/bench/input", result = "/tabletop/objects", axis = "/bench_pcl/plane/axis";
  std::string frames_out, rss_out, frame_id = "camera_rgb_optical_frame";
  std::string summary_out;  // nodelet: where the summary lines go (else stdout)
  int manager_pid = 0, rate_frames = 300, max_frames = 300, warmup = 10, rss_every = 100;
  double rate = 30.0, timeout = 2.0;
  // interleaved: a second system (see kUsage)
  std::string pair_input, pair_result, pair_names = "a,b";
  int pair_pid = 0, pair_frames = 200, pair_block = 25, pair_run = 5;
  // interleaved between two feeders (see kUsage)
  std::string turn_topic, turn_name = "system";
  int turn_id = 0, turn_frames = 200, turn_run = 5, turn_block = 25;
};

Options parse(const std::vector<std::string>& args)
{
  Options o;
  for (std::size_t i = 0; i < args.size(); ++i)
  {
    const std::string& a = args[i];
    auto next = [&]() -> std::string
    {
      if (i + 1 >= args.size()) throw std::invalid_argument(a + " needs a value");
      return args[++i];
    };
    if (a == "--system")
      o.system = next();
    else if (a == "--scenes")
      o.scenes = next();
    else if (a == "--manager-pid")
      o.manager_pid = std::stoi(next());
    else if (a == "--input")
      o.input = next();
    else if (a == "--result")
      o.result = next();
    else if (a == "--axis")
      o.axis = next();
    else if (a == "--rate-frames")
      o.rate_frames = std::stoi(next());
    else if (a == "--max-frames")
      o.max_frames = std::stoi(next());
    else if (a == "--warmup")
      o.warmup = std::stoi(next());
    else if (a == "--rate")
      o.rate = std::stod(next());
    else if (a == "--timeout")
      o.timeout = std::stod(next());
    else if (a == "--frames-out")
      o.frames_out = next();
    else if (a == "--rss-out")
      o.rss_out = next();
    else if (a == "--rss-every")
      o.rss_every = std::stoi(next());
    else if (a == "--frame-id")
      o.frame_id = next();
    else if (a == "--summary-out")
      o.summary_out = next();
    else if (a == "--pair-input")
      o.pair_input = next();
    else if (a == "--pair-result")
      o.pair_result = next();
    else if (a == "--pair-pid")
      o.pair_pid = std::stoi(next());
    else if (a == "--pair-frames")
      o.pair_frames = std::stoi(next());
    else if (a == "--pair-names")
      o.pair_names = next();
    else if (a == "--pair-block")
      o.pair_block = std::stoi(next());
    else if (a == "--pair-run")
      o.pair_run = std::stoi(next());
    else if (a == "--turn-topic")
      o.turn_topic = next();
    else if (a == "--turn-id")
      o.turn_id = std::stoi(next());
    else if (a == "--turn-name")
      o.turn_name = next();
    else if (a == "--turn-frames")
      o.turn_frames = std::stoi(next());
    else if (a == "--turn-run")
      o.turn_run = std::stoi(next());
    else if (a == "--turn-block")
      o.turn_block = std::stoi(next());
    else if (a == "--help" || a == "-h")
    {
      std::cout << kUsage;
      std::exit(0);
    }
    else
      throw std::invalid_argument("unknown argument " + a);
  }
  if (o.system != "ours" && o.system != "pcl_ros") throw std::invalid_argument("--system must be ours or pcl_ros");
  if (o.scenes.empty() || o.manager_pid < 0) throw std::invalid_argument("--scenes and --manager-pid are required");
  if (o.rate_frames < 0 || o.max_frames < 0 || o.warmup < 0 || o.rate <= 0 || o.timeout <= 0 || o.rss_every < 1)
    throw std::invalid_argument("bad numbers");
  if (!o.pair_input.empty() &&
      (o.pair_result.empty() || o.pair_pid <= 0 || o.pair_frames < 1 || o.pair_block < 1 || o.pair_run < 1 ||
       o.pair_names.find(',') == std::string::npos || o.pair_input == o.input || o.pair_result == o.result))
    throw std::invalid_argument(
        "--pair-input needs --pair-result and --pair-pid of another system, "
        "--pair-frames, --pair-block and --pair-run >= 1, --pair-names A,B");
  if (!o.turn_topic.empty() &&
      ((o.turn_id != 0 && o.turn_id != 1) || o.turn_frames < 1 || o.turn_run < 1 || o.turn_block < 1))
    throw std::invalid_argument("--turn-topic needs --turn-id 0 or 1, --turn-frames, --turn-run and --turn-block >= 1");
  return o;
}

/// What came back for one frame.
struct Arrival
{
  double first = 0.0;  ///< monotonic seconds of the first result message
  double last = 0.0;   ///< ... of the last one
  int messages = 0;
  int objects = 0;  ///< objects in the ObjectArray, or number of cluster clouds
};

/// \brief One line `key=v1;v2;...` (per-block figures of the interleaved phase).
inline void printList(std::FILE* out, const char* key, const std::vector<double>& values)
{
  std::fprintf(out, "%s=", key);
  for (std::size_t i = 0; i < values.size(); ++i) std::fprintf(out, "%s%.4f", i ? ";" : "", values[i]);
  std::fprintf(out, "\n");
  std::fflush(out);
}

class Driver
{
public:
  /// manager_pid 0 = this process (the feeder nodelet); summary lines go to \p out.
  Driver(const Options& o, std::FILE* out) : o_(o), out_(out) {}

  /// Asks run() to return soon (the feeder nodelet's unloading).
  void stop() { stop_ = true; }

  void load()
  {
    tabletop::PipelineParams params;
    params.normals.num_threads = 1;
    const tabletop::TabletopPipeline pipeline(params);
    for (const std::string& path : tabletop::bench::readLines(o_.scenes))
    {
      const tabletop::LoadedCloud c = tabletop::loadCloud(path);
      pcl::PointCloud<pcl::PointXYZRGB> cloud;
      tabletop::withTypedCloud(c,
                               [&](const auto& typed)
                               {
                                 pcl::copyPointCloud(typed, cloud);
                                 return 0;
                               });
      Eigen::Vector3f axis(0.f, -1.f, 0.f);
      if (o_.system == "pcl_ros")
      {
        tabletop::PipelineResult<pcl::PointXYZRGB> r;
        pipeline.process(cloud, r);
        if (r.plane.axis_used.norm() > 0.5f) axis = r.plane.axis_used.normalized();
      }
      sensor_msgs::PointCloud2Ptr msg(new sensor_msgs::PointCloud2);
      pcl::PCLPointCloud2 blob;
      pcl::toPCLPointCloud2(cloud, blob);
      pcl_conversions::moveFromPCL(blob, *msg);
      msg->header.frame_id = o_.frame_id;
      feeder_bytes_ += msg->data.size();
      clouds_.push_back(msg);
      axes_.push_back(axis);
    }
    if (clouds_.empty()) throw std::runtime_error("no scenes in " + o_.scenes);
    // In the manager (the feeder nodelet), what loading freed would stay in the heap (the raised trim
    // threshold) and count as the system's peak RSS: give it back before anything is measured.
    // The loading's own peak is reset too (VmHWM from here on; "5" > clear_refs, Linux >= 4.0).
    if (o_.manager_pid == 0)
    {
      malloc_trim(0);
      std::FILE* f = std::fopen("/proc/self/clear_refs", "w");
      if (f)
      {
        std::fputs("5", f);
        std::fclose(f);
      }
    }
  }

  ~Driver()
  {
    if (spinner_) spinner_->stop();
  }

  /// Connects to the system and warms it up (closed loop until --warmup results came back); false,
  /// said on stderr, when it cannot.
  bool prepare()
  {
    ros::NodeHandle nh;
    nh.setCallbackQueue(&queue_);  // its own spinner, whatever process it runs in
    pub_ = nh.advertise<sensor_msgs::PointCloud2>(o_.input, 2);
    if (o_.system == "pcl_ros")
    {
      axis_pub_ = nh.advertise<pcl_msgs::ModelCoefficients>(o_.axis, 1, true);
      sub_ = nh.subscribe(o_.result, 50, &Driver::onClusters, this, ros::TransportHints().tcpNoDelay());
    }
    else
      sub_ = nh.subscribe(o_.result, 10, &Driver::onObjects, this, ros::TransportHints().tcpNoDelay());
    spinner_.reset(new ros::AsyncSpinner(1, &queue_));
    spinner_->start();

    // Wait until the system is connected both ways (lazy nodelets subscribe their inputs once
    // their outputs have a subscriber).
    const double connect_deadline = now() + 30.0;
    while (alive() && (pub_.getNumSubscribers() == 0 || sub_.getNumPublishers() == 0))
    {
      if (now() > connect_deadline)
      {
        std::cerr << "tabletop_bench_driver: no connection to " << o_.input << " / " << o_.result << "\n";
        return false;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));

    // Warm-up: closed loop until o_.warmup results came back (at most 3 * warmup + 5 tries).
    int got = 0;
    for (int i = 0; got < o_.warmup && i < 3 * o_.warmup + 5 && alive(); ++i)
      got += sendAndWait(i % static_cast<int>(clouds_.size())) ? 1 : 0;
    if (got < o_.warmup)
    {
      std::cerr << "tabletop_bench_driver: warm-up: only " << got << " of " << o_.warmup << " results from "
                << o_.result << "\n";
      return false;
    }
    return true;
  }

  /// One closed-loop frame of scene k % scenes: true, and its record, when its result came back
  /// within --timeout.
  bool closedLoopFrame(int k, FrameRecord& record)
  {
    const int scene = k % static_cast<int>(clouds_.size());
    const int frame = send(scene);
    std::unique_lock<std::mutex> lock(mutex_);
    if (!cv_.wait_for(lock, std::chrono::duration<double>(o_.timeout), [&] { return arrivals_.count(frame) > 0; }))
      return false;
    const double sent = sent_.back().second;
    const Arrival& a = arrivals_[frame];
    record = {frame, scene, (a.last - sent) * 1e3, a.objects, sent};
    return true;
  }

  int managerPid() const { return o_.manager_pid; }

  /// One phase's summary line (what bench/run's parse_summary reads).
  void summary(const std::string& system, const std::string& mode, std::size_t frames, int dropped, double wall,
               double cpu, long hwm, long rss_start, long rss_end)
  {
    std::fprintf(out_,
                 "system=%s mode=%s frames=%zu dropped=%d wall_s=%.4f cpu_s=%.4f vmhwm_kb=%ld rss_start_kb=%ld "
                 "rss_end_kb=%ld scenes=%zu late_messages=%d feeder_kb=%zu copies=%d\n",
                 system.c_str(), mode.c_str(), frames, dropped, wall, cpu, hwm, rss_start, rss_end, clouds_.size(),
                 late_, o_.manager_pid == 0 ? feeder_bytes_ / 1024 : std::size_t(0), copies_);
    std::fflush(out_);
  }
  bool alive() const { return ros::ok() && !stop_; }
  static double now() { return tabletop::bench::monotonicSeconds(); }

  int run()
  {
    if (!prepare()) return 1;
    if (!o_.turn_topic.empty()) return turns();
    // One connection for both phases: pcl_ros 1.7.5's lazy nodelets do not come back after
    // their subscribers left and came again, so the phases share one driver.
    if (o_.rate_frames > 0) measure("rate", o_.rate, o_.rate_frames);
    if (o_.max_frames > 0)
    {
      if (o_.rate_frames > 0) std::this_thread::sleep_for(std::chrono::seconds(1));
      measure("max", 0.0, o_.max_frames);
    }
    spinner_->stop();
    return 0;
  }

private:
  /// --turn-topic: closed loop in turns with another feeder (another system's manager). Turn j covers
  /// frames [j * run, (j + 1) * run); feeder 0 takes turn j once the other has done j turns, feeder 1
  /// once the other has done j + 1. Prints the summary line (mode=interleaved) and
  /// `interleaved_cpu_blocks=` (this manager's CPU seconds per block of whole turns, the same turns
  /// for both feeders, so bench/run divides them block by block).
  int turns()
  {
    ros::NodeHandle nh;
    nh.setCallbackQueue(&queue_);
    long other = -1;
    const std::string mine = o_.turn_topic + "/" + std::to_string(o_.turn_id);
    const std::string theirs = o_.turn_topic + "/" + std::to_string(1 - o_.turn_id);
    ros::Publisher done_pub = nh.advertise<std_msgs::UInt32>(mine, 1, true);
    ros::Subscriber other_sub = nh.subscribe<std_msgs::UInt32>(theirs, 10,
                                                               boost::function<void(const std_msgs::UInt32::ConstPtr&)>(
                                                                   [&](const std_msgs::UInt32::ConstPtr& m)
                                                                   {
                                                                     {
                                                                       std::lock_guard<std::mutex> lock(mutex_);
                                                                       other = std::max<long>(other, m->data);
                                                                     }
                                                                     cv_.notify_all();
                                                                   }));
    auto say = [&](uint32_t turns_done)
    {
      std_msgs::UInt32 m;
      m.data = turns_done;
      done_pub.publish(m);
    };
    say(0);  // ready
    const int n_turns = (o_.turn_frames + o_.turn_run - 1) / o_.turn_run;
    std::vector<FrameRecord> records;
    std::vector<double> blocks;
    int dropped = 0, in_block = 0;
    const long rss_start = processStatusKb(o_.manager_pid, "VmRSS");
    double cpu0 = -1, block0 = -1, t0 = 0;
    for (int j = 0; j < n_turns && alive(); ++j)
    {
      const long needed = o_.turn_id == 0 ? j : j + 1;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        if (!cv_.wait_for(lock, std::chrono::seconds(j == 0 ? 60 : 30), [&] { return other >= needed || !alive(); }))
        {
          std::cerr << "tabletop_bench_driver: " << theirs << " did not take its turn " << needed << "\n";
          return 1;
        }
      }
      if (j == 0)
      {
        cpu0 = block0 = processCpuSeconds(o_.manager_pid);
        t0 = now();
      }
      const int k1 = std::min(o_.turn_frames, (j + 1) * o_.turn_run);
      for (int k = j * o_.turn_run; k < k1; ++k)
      {
        FrameRecord r;
        if (closedLoopFrame(k, r))
          records.push_back(r);
        else
          ++dropped;
      }
      in_block += k1 - j * o_.turn_run;
      if (in_block >= o_.turn_block)
      {
        const double c = processCpuSeconds(o_.manager_pid);
        blocks.push_back(c - block0);
        block0 = c;
        in_block = 0;
      }
      say(static_cast<uint32_t>(j + 1));
    }
    const double wall = now() - t0;
    const double cpu = processCpuSeconds(o_.manager_pid) - cpu0;
    if (!o_.frames_out.empty() && !writeFrames(o_.frames_out + "_interleaved.csv", records))
      throw std::runtime_error("cannot write " + o_.frames_out + "_interleaved.csv");
    summary(o_.turn_name, "interleaved", records.size(), dropped, wall, cpu, processStatusKb(o_.manager_pid, "VmHWM"),
            rss_start, processStatusKb(o_.manager_pid, "VmRSS"));
    printList(out_, "interleaved_cpu_blocks", blocks);
    // the other feeder may still wait for this one's last turn: it was said, and is latched
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    return records.empty() ? 1 : 0;
  }

  /// One measured phase: rate > 0 fixed rate, else closed loop. Prints its summary line.
  void measure(const std::string& mode, double rate, int frames)
  {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      arrivals_.clear();
      sent_.clear();
    }
    std::vector<std::pair<int, long>> rss;
    const long rss_start = tabletop::bench::processStatusKb(o_.manager_pid, "VmRSS");
    const double cpu0 = tabletop::bench::processCpuSeconds(o_.manager_pid);
    const double t0 = now() + 0.02;
    for (int k = 0; k < frames && alive(); ++k)
    {
      const int scene = k % static_cast<int>(clouds_.size());
      if (rate > 0)
      {
        const double due = t0 + k / rate;
        const double wait = due - now();
        if (wait > 0) std::this_thread::sleep_for(std::chrono::duration<double>(wait));
        send(scene);
      }
      else
        sendAndWait(scene);
      if (!o_.rss_out.empty() && (k + 1) % o_.rss_every == 0)
        rss.emplace_back(k + 1, tabletop::bench::processStatusKb(o_.manager_pid, "VmRSS"));
    }
    // let the last frames finish: until every frame has a result or nothing arrived for timeout s
    double last_change = now();
    std::size_t last_count = 0;
    while (alive())
    {
      std::size_t count;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        count = arrivals_.size();
      }
      if (count >= static_cast<std::size_t>(frames)) break;
      if (count != last_count) last_count = count, last_change = now();
      if (now() - last_change > o_.timeout) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));  // trailing cluster messages
    double end;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      end = t0;
      for (const auto& a : arrivals_) end = std::max(end, a.second.last);
    }
    const double cpu = tabletop::bench::processCpuSeconds(o_.manager_pid) - cpu0;
    const long hwm = tabletop::bench::processStatusKb(o_.manager_pid, "VmHWM");
    const long rss_end = tabletop::bench::processStatusKb(o_.manager_pid, "VmRSS");

    std::vector<tabletop::bench::FrameRecord> records;
    int dropped = 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (const auto& s : sent_)
      {
        auto it = arrivals_.find(s.first);
        if (it == arrivals_.end())
        {
          ++dropped;
          continue;
        }
        records.push_back({s.first, s.first % static_cast<int>(clouds_.size()), (it->second.last - s.second) * 1e3,
                           it->second.objects, s.second});
      }
    }
    const std::string frames_out = o_.frames_out.empty() ? "" : o_.frames_out + "_" + mode + ".csv";
    const std::string rss_out = o_.rss_out.empty() ? "" : o_.rss_out + "_" + mode + ".csv";
    if (!frames_out.empty() && !tabletop::bench::writeFrames(frames_out, records))
      throw std::runtime_error("cannot write " + frames_out);
    if (!rss_out.empty())
    {
      std::FILE* f = std::fopen(rss_out.c_str(), "w");
      if (!f) throw std::runtime_error("cannot write " + rss_out);
      std::fprintf(f, "frame,vmrss_kb\n");
      for (const auto& s : rss) std::fprintf(f, "%d,%ld\n", s.first, s.second);
      std::fclose(f);
    }
    summary(o_.system, mode, records.size(), dropped, end - t0, cpu, hwm, rss_start, rss_end);
  }

  /// Publishes frame number frame_counter_ (scene given); returns the frame number.
  int send(int scene)
  {
    const int frame = frame_counter_++;
    if (o_.system == "pcl_ros")
    {
      pcl_msgs::ModelCoefficients axis;
      axis.header.frame_id = o_.frame_id;
      axis.values = {axes_[scene].x(), axes_[scene].y(), axes_[scene].z()};
      if (axis.values != last_axis_)
      {
        axis_pub_.publish(axis);
        last_axis_ = axis.values;
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      }
    }
    // The scene's own message with this frame's header: every subscriber is in another process, so
    // publish() serializes it before it returns (roscpp copies only for same-process subscribers) and
    // the next frame may change the header again. A copy per frame cost the driver 9.8 MB of copying
    // on the same 2 cores as the system measured.
    // In the same process (the feeder nodelet) a subscriber may still hold the scene's message from
    // its last round (a slow or dropped frame): then this frame gets a copy of its own.
    if (!clouds_[scene].unique())
    {
      clouds_[scene] = boost::make_shared<sensor_msgs::PointCloud2>(*clouds_[scene]);
      ++copies_;
    }
    const sensor_msgs::PointCloud2Ptr& msg = clouds_[scene];
    const ros::Time t = ros::Time::now();
    const uint64_t us = (t.toNSec() / 1000000ull) * 1000ull + static_cast<uint64_t>(frame % 1000);
    msg->header.stamp.fromNSec(us * 1000ull);
    msg->header.seq = static_cast<uint32_t>(frame);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      pending_[static_cast<int64_t>(us)] = frame;
      if (pending_.size() > 4000) pending_.erase(pending_.begin());
      sent_.emplace_back(frame, now());
    }
    pub_.publish(msg);
    return frame;
  }

  bool sendAndWait(int scene)
  {
    const int frame = send(scene);
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_for(lock, std::chrono::duration<double>(o_.timeout), [&] { return arrivals_.count(frame) > 0; });
  }

  /// Frame number of a result stamp: the sent stamp at most 999 ms earlier with the same last
  /// three microsecond digits (pcl_ros adds i ms to the i-th cluster). -1 if none.
  int frameOf(const ros::Time& stamp) const
  {
    const int64_t us = static_cast<int64_t>(stamp.toNSec() / 1000ull);
    auto it = pending_.upper_bound(us);
    while (it != pending_.begin())
    {
      --it;
      const int64_t d = us - it->first;
      if (d >= 1000000) break;
      if (d % 1000 == 0) return it->second;
    }
    return -1;
  }

  void record(const ros::Time& stamp, int objects, bool count_messages)
  {
    const double t = now();
    std::lock_guard<std::mutex> lock(mutex_);
    const int frame = frameOf(stamp);
    if (frame < 0)
    {
      ++late_;
      return;
    }
    Arrival& a = arrivals_[frame];
    if (a.messages == 0) a.first = t;
    a.last = t;
    ++a.messages;
    a.objects = count_messages ? a.messages : objects;
    cv_.notify_all();
  }

  void onObjects(const tabletop_segmentation::ObjectArray::ConstPtr& msg)
  {
    record(msg->header.stamp, static_cast<int>(msg->objects.size()), false);
  }

  void onClusters(const sensor_msgs::PointCloud2::ConstPtr& msg) { record(msg->header.stamp, 0, true); }

  Options o_;
  std::FILE* out_;
  std::atomic<bool> stop_{false};
  ros::CallbackQueue queue_;
  std::unique_ptr<ros::AsyncSpinner> spinner_;
  std::size_t feeder_bytes_ = 0;  // the scenes' data held by the driver
  int copies_ = 0;                // frames published as a copy (the scene's message was still in use)
  std::vector<sensor_msgs::PointCloud2Ptr> clouds_;
  std::vector<Eigen::Vector3f> axes_;
  std::vector<float> last_axis_;
  ros::Publisher pub_, axis_pub_;
  ros::Subscriber sub_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::map<int64_t, int> pending_;            // sent stamp (us) -> frame
  std::vector<std::pair<int, double>> sent_;  // frame, publish time (measured frames)
  std::map<int, Arrival> arrivals_;           // frame -> result arrival
  int frame_counter_ = 0;
  int late_ = 0;  // result messages that matched no frame
};

/// \brief --pair-input: two systems of one kind, each in its own manager, closed loop, in turns of
/// --pair-run frames: frames k .. k + run - 1 (scene k % scenes, ...) go to the first system, then the
/// same scenes to the second, and so on. Both get the same scenes in the same host state, so their
/// CPU per frame can be compared without the host's drift between rounds (bench/run --interleave);
/// a turn of a few frames keeps most frames' caches as warm as in a round of their own (the first of
/// a turn follows the other system's frames). Prints one summary line per system
/// (mode=interleaved; its CPU is its manager's over the whole phase, the other system idle
/// meanwhile) and one line `interleaved blocks=` with the first system's CPU over the second's per
/// block of at least --pair-block frames each (whole turns).
inline int interleave(const Options& o, std::FILE* out)
{
  Options ob = o;
  ob.input = o.pair_input;
  ob.result = o.pair_result;
  ob.manager_pid = o.pair_pid;
  const std::size_t comma = o.pair_names.find(',');
  const std::string names[2] = {o.pair_names.substr(0, comma), o.pair_names.substr(comma + 1)};
  Driver a(o, out), b(ob, out);
  a.load();
  b.load();
  if (!a.prepare() || !b.prepare()) return 1;
  Driver* d[2] = {&a, &b};
  std::vector<FrameRecord> records[2];
  int dropped[2] = {0, 0};
  long rss_start[2];
  double cpu0[2], block0[2];
  for (int i = 0; i < 2; ++i)
  {
    rss_start[i] = processStatusKb(d[i]->managerPid(), "VmRSS");
    cpu0[i] = block0[i] = processCpuSeconds(d[i]->managerPid());
  }
  std::vector<double> blocks;
  const double t0 = Driver::now();
  int in_block = 0;
  for (int k0 = 0; k0 < o.pair_frames && a.alive(); k0 += o.pair_run)
  {
    const int k1 = std::min(o.pair_frames, k0 + o.pair_run);
    for (int i = 0; i < 2; ++i)
      for (int k = k0; k < k1; ++k)
      {
        FrameRecord r;
        if (d[i]->closedLoopFrame(k, r))
          records[i].push_back(r);
        else
          ++dropped[i];
      }
    in_block += k1 - k0;
    if (in_block >= o.pair_block)
    {
      in_block = 0;
      const double ca = processCpuSeconds(a.managerPid()), cb = processCpuSeconds(b.managerPid());
      if (cb > block0[1]) blocks.push_back((ca - block0[0]) / (cb - block0[1]));
      block0[0] = ca;
      block0[1] = cb;
    }
  }
  const double wall = Driver::now() - t0;
  for (int i = 0; i < 2; ++i)
  {
    const double cpu = processCpuSeconds(d[i]->managerPid()) - cpu0[i];
    const std::string frames_out = o.frames_out.empty() ? "" : o.frames_out + "_" + names[i] + "_interleaved.csv";
    if (!frames_out.empty() && !writeFrames(frames_out, records[i]))
      throw std::runtime_error("cannot write " + frames_out);
    d[i]->summary(names[i], "interleaved", records[i].size(), dropped[i], wall, cpu,
                  processStatusKb(d[i]->managerPid(), "VmHWM"), rss_start[i],
                  processStatusKb(d[i]->managerPid(), "VmRSS"));
  }
  printList(out, "interleaved blocks", blocks);
  return dropped[0] + dropped[1] == 2 * o.pair_frames ? 1 : 0;
}

}  // namespace bench
}  // namespace tabletop
