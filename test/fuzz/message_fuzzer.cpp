#include "message_fuzzer.h"

#include <diagnostic_msgs/DiagnosticArray.h>
#include <ros/master.h>
#include <ros/network.h>
#include <signal.h>
#include <tabletop_segmentation/ObjectArray.h>
#include <xmlrpcpp/XmlRpcClient.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <fstream>
#include <memory>
#include <mutex>
#include <sstream>

namespace tabletop
{
namespace fuzz
{

using tabletop_segmentation::ObjectArray;

int nodePid(const std::string& node)
{
  XmlRpc::XmlRpcValue req, res, payload;
  req[0] = ros::this_node::getName();
  req[1] = node;
  if (!ros::master::execute("lookupNode", req, res, payload, false) ||
      payload.getType() != XmlRpc::XmlRpcValue::TypeString)
    return -1;
  std::string host;
  uint32_t port = 0;
  if (!ros::network::splitURI(static_cast<std::string>(payload), host, port)) return -1;
  XmlRpc::XmlRpcClient client(host.c_str(), int(port), "/");
  XmlRpc::XmlRpcValue args, out;
  args[0] = ros::this_node::getName();
  if (!client.execute("getPid", args, out) || out.getType() != XmlRpc::XmlRpcValue::TypeArray || out.size() < 3 ||
      out[2].getType() != XmlRpc::XmlRpcValue::TypeInt)
    return -1;
  return static_cast<int>(out[2]);
}

long rssKb(int pid)
{
  if (pid <= 0) return -1;
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

namespace
{

bool alive(int pid)
{
  return pid > 0 && ::kill(pid, 0) == 0 && rssKb(pid) >= 0;
}

/// The warm-up's frames are stamped from here on, one second apart, far from the stream's stamps.
constexpr uint32_t kWarmUpSec = 1600000000;
constexpr int kWarmUpFrames = 60;

bool warmUpStamp(const ros::Time& t)
{
  return t.sec >= kWarmUpSec && t.sec < kWarmUpSec + kWarmUpFrames && t.nsec == 0;
}

/// The results of one pipeline, in arrival order.
struct Inbox
{
  std::mutex mutex;
  std::condition_variable cv;
  std::deque<ObjectArray::ConstPtr> results;
  ros::Subscriber sub;

  void push(const ObjectArray::ConstPtr& m)
  {
    {
      std::lock_guard<std::mutex> lock(mutex);
      results.push_back(m);
    }
    cv.notify_all();
  }

  /// The result with this header, waiting until `deadline`; results before it are counted as
  /// `skipped` (answers that came after their own time limit), except late answers to the
  /// warm-up's frames, which are not the stream's.
  ObjectArray::ConstPtr take(const std_msgs::Header& h, std::chrono::steady_clock::time_point deadline,
                             std::size_t& skipped)
  {
    std::unique_lock<std::mutex> lock(mutex);
    for (;;)
    {
      while (!results.empty())
      {
        ObjectArray::ConstPtr m = results.front();
        results.pop_front();
        if (m->header.stamp == h.stamp && m->header.frame_id == h.frame_id) return m;
        if (!warmUpStamp(m->header.stamp) || warmUpStamp(h.stamp)) ++skipped;
      }
      if (cv.wait_until(lock, deadline) == std::cv_status::timeout && results.empty()) return nullptr;
    }
  }
};

/// The median of each tenth of the samples (ten values; fewer samples than ten: each its own).
std::vector<long> tenthMedians(const std::vector<long>& samples)
{
  std::vector<long> out;
  const std::size_t n = samples.size(), parts = std::min<std::size_t>(10, n);
  for (std::size_t i = 0; i < parts; ++i)
  {
    std::vector<long> part(samples.begin() + long(i * n / parts), samples.begin() + long((i + 1) * n / parts));
    std::nth_element(part.begin(), part.begin() + long(part.size() / 2), part.end());
    out.push_back(part[part.size() / 2]);
  }
  return out;
}

std::string inMb(const std::vector<long>& kb)
{
  std::ostringstream s;
  for (std::size_t i = 0; i < kb.size(); ++i) s << (i ? " " : "") << (kb[i] < 0 ? -1 : (kb[i] + 512) / 1024);
  return s.str();
}

}  // namespace

bool MessageFuzzReport::passed() const
{
  for (const auto& p : pipelines)
    if (p.crashed || p.hung || p.missing > 0 || p.broken_promise > 0 || !p.rss_flat) return false;
  return !pipelines.empty() && fuzzer_errors == 0 && sent == requested;  // a run that stopped early did not pass
}

std::string MessageFuzzReport::summary() const
{
  std::ostringstream s;
  s << sent << " of " << requested << " messages sent (" << valid << " valid, " << invalid << " invalid, " << any
    << " either), fuzzer errors " << fuzzer_errors << ", in " << seconds << " s\n";
  for (const auto& p : pipelines)
    s << "  " << p.prefix << ": crashed " << (p.crashed ? "yes" : "no") << ", hung " << (p.hung ? "yes" : "no")
      << ", answered " << p.answered << " (ok " << p.ok << ", empty " << p.empty << "), frames without a result "
      << p.missing << ", late or foreign results " << p.wrong_header << ", broken promises " << p.broken_promise << "; "
      << p.manager << " RSS start " << p.rss_start_kb << " kB, end " << p.rss_end_kb << " kB, max " << p.rss_max_kb
      << " kB, max of the second half " << p.rss_second_half_max_kb << " kB\n"
      << "    RSS median per tenth of the run (MB): " << inMb(p.rss_tenths_kb)
      << (p.rss_samples_kb.size() < kFlatRssMinSamples ? " (too few samples to judge)"
                                                       : (p.rss_flat ? " (flat)" : " (NOT flat)"))
      << "; heap in use (MB): " << inMb(p.heap_tenths_kb) << "\n";
  for (const auto& f : failures) s << "  " << f << "\n";
  s << (passed() ? "PASSED" : "FAILED");
  return s.str();
}

MessageFuzzReport runMessageFuzz(ros::NodeHandle& nh, const MessageFuzzOptions& opts,
                                 const std::function<void(const MessageFuzzReport&)>& progress)
{
  MessageFuzzReport rep;
  rep.requested = opts.messages > opts.first ? opts.messages - opts.first : 0;
  const auto t0 = std::chrono::steady_clock::now();
  const CloudSeeds seeds = makeCloudSeeds(opts.seed);
  ros::Publisher pub = nh.advertise<sensor_msgs::PointCloud2>(opts.input, 2);
  std::vector<std::unique_ptr<Inbox>> inboxes;
  std::vector<int> pids;
  for (const auto& prefix : opts.prefixes)
  {
    PipelineTotals t;
    t.prefix = prefix;
    t.manager = prefix + "/manager";
    rep.pipelines.push_back(t);
    inboxes.emplace_back(new Inbox);
    Inbox* box = inboxes.back().get();
    box->sub =
        nh.subscribe<ObjectArray>(prefix + "/objects", 1000, [box](const ObjectArray::ConstPtr& m) { box->push(m); });
  }
  // The managers' heap in use, from their stages' "memory" diagnostics (status names are
  // "<prefix>/<stage>: memory"). Shared with the callback, which may outlive this function's frame.
  struct HeapReports
  {
    std::mutex mutex;
    std::vector<long> kb;
  };
  auto heap = std::make_shared<HeapReports>();
  heap->kb.assign(opts.prefixes.size(), -1);
  std::vector<std::string> heap_names;
  for (const auto& prefix : opts.prefixes)
    heap_names.push_back((prefix.rfind('/', 0) == 0 ? prefix.substr(1) : prefix) + "/");
  ros::Subscriber diagnostics = nh.subscribe<diagnostic_msgs::DiagnosticArray>(
      "/diagnostics", 100,
      [heap, heap_names](const diagnostic_msgs::DiagnosticArray::ConstPtr& a)
      {
        static const std::string task = ": memory";
        for (const auto& st : a->status)
        {
          const std::string name = st.name.rfind('/', 0) == 0 ? st.name.substr(1) : st.name;
          if (name.size() < task.size() || name.compare(name.size() - task.size(), task.size(), task) != 0) continue;
          for (std::size_t k = 0; k < heap_names.size(); ++k)
            if (name.compare(0, heap_names[k].size(), heap_names[k]) == 0)
              for (const auto& kv : st.values)
                if (kv.key == "heap in use kB")
                {
                  std::lock_guard<std::mutex> lock(heap->mutex);
                  heap->kb[k] = std::atol(kv.value.c_str());
                }
        }
      });
  auto fail = [&](const std::string& line)
  {
    if (rep.failures.size() < 50) rep.failures.push_back(line);
  };
  // Every pipeline subscribed, and answering: valid frames (stamped before the stream) until each
  // answered one.
  const auto wait_until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (pub.getNumSubscribers() < opts.prefixes.size() && std::chrono::steady_clock::now() < wait_until && ros::ok())
    ros::WallDuration(0.05).sleep();
  std::vector<bool> warm(opts.prefixes.size(), false);
  for (int attempt = 0; attempt < kWarmUpFrames && ros::ok(); ++attempt)
  {
    sensor_msgs::PointCloud2 c = seeds.clouds[0];
    c.header.frame_id = "camera_rgb_optical_frame";
    c.header.stamp = ros::Time(kWarmUpSec + uint32_t(attempt), 0);
    pub.publish(c);
    bool all = true;
    for (std::size_t k = 0; k < inboxes.size(); ++k)
    {
      std::size_t skipped = 0;
      if (!warm[k])
        warm[k] =
            inboxes[k]->take(c.header, std::chrono::steady_clock::now() + std::chrono::seconds(1), skipped) != nullptr;
      all = all && warm[k];
    }
    if (all) break;
  }
  // Late answers to the warm-up's earlier frames may still come: take() passes over them.
  // RSS over the run, so growth that plateaus can be told from a leak (the CSV is written as the
  // samples come, so a run that is killed still has them).
  std::ofstream csv;
  auto sample = [&]()
  {
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    rep.rss_sent.push_back(rep.sent);
    if (csv.is_open()) csv << rep.sent << "," << s;
    for (std::size_t k = 0; k < pids.size(); ++k)
    {
      PipelineTotals& t = rep.pipelines[k];
      const long kb = rssKb(pids[k]);
      t.rss_samples_kb.push_back(kb);
      t.rss_max_kb = std::max(t.rss_max_kb, kb);
      long heap_kb;
      {
        std::lock_guard<std::mutex> lock(heap->mutex);
        heap_kb = heap->kb[k];
      }
      t.heap_samples_kb.push_back(heap_kb);
      if (csv.is_open()) csv << "," << kb << "," << heap_kb;
    }
    if (csv.is_open()) csv << std::endl;
  };
  for (std::size_t k = 0; k < rep.pipelines.size(); ++k)
  {
    pids.push_back(nodePid(rep.pipelines[k].manager));
    rep.pipelines[k].rss_start_kb = rep.pipelines[k].rss_max_kb = rssKb(pids.back());
    if (!warm[k])
    {
      rep.pipelines[k].hung = !(rep.pipelines[k].crashed = !alive(pids.back()));
      fail(rep.pipelines[k].prefix + ": no answer to a valid frame before the stream");
    }
  }
  if (!opts.rss_csv.empty())
  {
    csv.open(opts.rss_csv, std::ios::app);
    csv << "sent,seconds";
    for (const auto& p : rep.pipelines) csv << "," << p.manager << " RSS kB," << p.manager << " heap in use kB";
    csv << std::endl;
  }
  sample();
  if (std::find(warm.begin(), warm.end(), false) != warm.end())
  {
    rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return rep;
  }

  std::mt19937 rng(opts.seed);
  std::vector<int> in_a_row(opts.prefixes.size(), 0);
  bool stop = false;
  for (std::size_t i = 0; i < opts.messages && !stop && ros::ok(); ++i)
  {
    // A mutation the fuzzer cannot make is its own bug: reported (the run fails), and the
    // message sent as the valid seed so that the stream goes on and N messages are N.
    CloudMutant m;
    try
    {
      m = mutateCloud(seeds, rng, i);
    }
    catch (const std::exception& e)
    {
      if (i >= opts.first)
      {
        ++rep.fuzzer_errors;
        fail("#" + std::to_string(i) + ": the fuzzer failed to make the message (" + e.what() + ")");
      }
      m = CloudMutant();
      m.cloud = seeds.clouds[0];
      m.cloud.header.frame_id = "camera_rgb_optical_frame";
      m.cloud.header.stamp = ros::Time(1700000000, 0) + ros::Duration(double(i) / 30.0);
      m.description = seeds.kinds[0] + ": valid (in place of the failed mutation)";
      m.expect = Expect::Valid;
    }
    if (i < opts.first) continue;
    ++rep.sent;
    if (m.expect == Expect::Valid)
      ++rep.valid;
    else if (m.expect == Expect::Invalid)
      ++rep.invalid;
    else
      ++rep.any;
    pub.publish(m.cloud);
    const auto deadline =
        std::chrono::steady_clock::now() +
        std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(opts.timeout_s));
    for (std::size_t k = 0; k < inboxes.size(); ++k)
    {
      PipelineTotals& t = rep.pipelines[k];
      const ObjectArray::ConstPtr r = inboxes[k]->take(m.cloud.header, deadline, t.wrong_header);
      const std::string where =
          "#" + std::to_string(i) + " " + t.prefix + " [" + expectName(m.expect) + "]" + m.description;
      if (!r)
      {
        ++t.missing;
        if (!alive(pids[k]))
        {
          t.crashed = true;
          fail(where + ": the manager died");
          stop = true;
        }
        else
        {
          fail(where + ": no result within " + std::to_string(opts.timeout_s) + " s");
          if (++in_a_row[k] >= 3)
          {
            t.hung = true;
            stop = true;
          }
        }
        continue;
      }
      in_a_row[k] = 0;
      ++t.answered;
      const bool ok = r->status.rfind("ok", 0) == 0;
      if (ok) ++t.ok;
      if (r->objects.empty()) ++t.empty;
      if (m.expect == Expect::Invalid && (r->status != "invalid input" || !r->objects.empty() || r->table.found))
      {
        ++t.broken_promise;
        fail(where + ": not refused (status '" + r->status + "', " + std::to_string(r->objects.size()) + " objects)");
      }
      if (m.expect == Expect::Valid && !ok)
      {
        ++t.broken_promise;
        fail(where + ": a valid frame answered with status '" + r->status + "'");
      }
    }
    if (i % 200 == 0)
      for (std::size_t k = 0; k < pids.size(); ++k)
        rep.pipelines[k].rss_max_kb = std::max(rep.pipelines[k].rss_max_kb, rssKb(pids[k]));
    if (opts.rss_every > 0 && rep.sent % opts.rss_every == 0) sample();
    if (progress && opts.progress_every > 0 && (i + 1) % opts.progress_every == 0)
    {
      rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      progress(rep);
    }
  }
  for (std::size_t k = 0; k < pids.size(); ++k)
  {
    if (!alive(pids[k]) && !rep.pipelines[k].crashed)
    {
      rep.pipelines[k].crashed = true;
      fail(rep.pipelines[k].prefix + ": the manager died");
    }
  }
  if (rep.sent < rep.requested)
    fail("stopped after " + std::to_string(rep.sent) + " of " + std::to_string(rep.requested) + " messages" +
         (ros::ok() ? "" : " (ROS shut down)"));
  if (rep.rss_sent.back() != rep.sent) sample();
  for (auto& t : rep.pipelines)
  {
    t.rss_end_kb = t.rss_samples_kb.back();
    for (std::size_t j = 0; j < rep.rss_sent.size(); ++j)
      if (2 * rep.rss_sent[j] >= rep.sent)
        t.rss_second_half_max_kb = std::max(t.rss_second_half_max_kb, t.rss_samples_kb[j]);
    t.rss_tenths_kb = tenthMedians(t.rss_samples_kb);
    t.heap_tenths_kb = tenthMedians(t.heap_samples_kb);
    t.rss_flat = t.rss_samples_kb.size() < kFlatRssMinSamples ||
                 double(t.rss_tenths_kb.back()) <= kFlatRssGrowth * double(t.rss_tenths_kb[1]);
  }
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rep;
}

}  // namespace fuzz
}  // namespace tabletop
