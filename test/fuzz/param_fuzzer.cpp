#include "param_fuzzer.h"

#include <dynamic_reconfigure/Reconfigure.h>
#include <ros/master.h>
#include <ros/topic.h>
#include <signal.h>
#include <tabletop_segmentation/ObjectArray.h>

#include <atomic>
#include <chrono>
#include <climits>
#include <cmath>
#include <condition_variable>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>

#include "message_fuzzer.h"  // nodePid

namespace tabletop
{
namespace fuzz
{

using dynamic_reconfigure::Config;
using dynamic_reconfigure::ConfigDescription;

std::vector<std::string> reconfigureServers(const std::string& prefix)
{
  std::vector<std::string> out;
  XmlRpc::XmlRpcValue req, res, payload;
  req[0] = ros::this_node::getName();
  if (!ros::master::execute("getSystemState", req, res, payload, true)) return out;
  XmlRpc::XmlRpcValue& services = payload[2];
  const std::string suffix = "/set_parameters";
  for (int i = 0; i < services.size(); ++i)
  {
    const std::string name = services[i][0];
    if (name.rfind(prefix + "/", 0) == 0 && name.size() > suffix.size() &&
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
      out.push_back(name.substr(0, name.size() - suffix.size()));
  }
  return out;
}

namespace
{

struct Param
{
  std::string name, type;  // int double bool str
  double min = 0, max = 0, dflt = 0;
  std::string dflt_str;
  bool dflt_bool = false;
};

struct Server
{
  std::string ns;
  std::vector<Param> params;
  Config current;  // as the server last reported it
};

template <class V>
const V* findIn(const std::vector<V>& v, const std::string& name)
{
  for (const auto& x : v)
    if (x.name == name) return &x;
  return nullptr;
}

bool valueOf(const Config& c, const Param& p, double& v)
{
  if (p.type == "double")
  {
    if (const auto* d = findIn(c.doubles, p.name)) return v = d->value, true;
  }
  else if (p.type == "int")
  {
    if (const auto* d = findIn(c.ints, p.name)) return v = d->value, true;
  }
  else if (p.type == "bool")
  {
    if (const auto* d = findIn(c.bools, p.name)) return v = d->value ? 1.0 : 0.0, true;
  }
  return false;
}

bool describe(const std::string& ns, ros::NodeHandle& nh, Server& s)
{
  const auto d = ros::topic::waitForMessage<ConfigDescription>(ns + "/parameter_descriptions", nh, ros::Duration(20.0));
  if (!d) return false;
  s.ns = ns;
  for (const auto& g : d->groups)
    for (const auto& pd : g.parameters)
    {
      Param p;
      p.name = pd.name;
      p.type = pd.type;
      double v = 0;
      p.min = -std::numeric_limits<double>::infinity();
      p.max = std::numeric_limits<double>::infinity();
      Param probe = p;
      if (valueOf(d->min, probe, v)) p.min = v;
      if (valueOf(d->max, probe, v)) p.max = v;
      if (valueOf(d->dflt, probe, v)) p.dflt = v;
      if (p.type == "bool") p.dflt_bool = p.dflt != 0.0;
      if (p.type == "str")
        if (const auto* sv = findIn(d->dflt.strs, p.name)) p.dflt_str = sv->value;
      s.params.push_back(p);
    }
  return !s.params.empty();
}

/// A service call that may not come back: run on its own thread, given up on after `timeout`.
bool callWithTimeout(const std::string& service, dynamic_reconfigure::Reconfigure& srv, double timeout)
{
  struct Shared
  {
    std::mutex m;
    std::condition_variable cv;
    bool done = false, ok = false;
    dynamic_reconfigure::Reconfigure srv;
  };
  auto shared = std::make_shared<Shared>();
  shared->srv = srv;
  std::thread(
      [shared, service]
      {
        dynamic_reconfigure::Reconfigure local = shared->srv;
        const bool ok = ros::service::call(service, local);
        std::lock_guard<std::mutex> lock(shared->m);
        shared->ok = ok;
        shared->srv = local;
        shared->done = true;
        shared->cv.notify_all();
      })
      .detach();
  std::unique_lock<std::mutex> lock(shared->m);
  if (!shared->cv.wait_for(lock, std::chrono::duration<double>(timeout), [&] { return shared->done; })) return false;
  srv = shared->srv;
  return shared->ok;
}

bool sameValue(double a, double b)
{
  return a == b || (std::isnan(a) && std::isnan(b));
}

}  // namespace

bool ParamFuzzReport::passed() const
{
  if (servers.empty() || unanswered_calls > 0 || adopted_out_of_range > 0) return false;
  for (bool c : crashed)
    if (c) return false;
  for (bool a : answered_after)
    if (!a) return false;
  return true;
}

std::string ParamFuzzReport::summary() const
{
  std::ostringstream s;
  s << servers.size() << " reconfigure servers, " << calls << " calls (" << out_of_range
    << " with a value out of range: " << refused << " refused, " << adopted_out_of_range
    << " adopted), in-range values accepted " << accepted << ", unanswered calls " << unanswered_calls << ", "
    << frames_sent << " frames sent\n";
  for (std::size_t k = 0; k < results.size(); ++k)
    s << "  pipeline " << k << ": " << results[k] << " results during the run, crashed " << (crashed[k] ? "yes" : "no")
      << ", answers after the defaults were restored " << (answered_after[k] ? "yes" : "no") << "\n";
  for (const auto& f : failures) s << "  " << f << "\n";
  s << (passed() ? "PASSED" : "FAILED");
  return s.str();
}

ParamFuzzReport runParamFuzz(ros::NodeHandle& nh, const ParamFuzzOptions& opts, const sensor_msgs::PointCloud2& scene)
{
  ParamFuzzReport rep;
  auto fail = [&](const std::string& line)
  {
    if (rep.failures.size() < 50) rep.failures.push_back(line);
  };
  const std::size_t np = opts.prefixes.size();
  rep.results.assign(np, 0);
  rep.crashed.assign(np, false);
  rep.answered_after.assign(np, false);

  // Results per pipeline; the last one's status and stamp (for the check after the run).
  std::mutex rmutex;
  std::condition_variable rcv;
  std::vector<std::size_t> counts(np, 0);
  std::vector<std::pair<ros::Time, std::string>> last(np);
  std::vector<ros::Subscriber> subs;
  for (std::size_t k = 0; k < np; ++k)
    subs.push_back(
        nh.subscribe<tabletop_segmentation::ObjectArray>(opts.prefixes[k] + "/objects", 100,
                                                         [&, k](const tabletop_segmentation::ObjectArray::ConstPtr& m)
                                                         {
                                                           std::lock_guard<std::mutex> lock(rmutex);
                                                           ++counts[k];
                                                           last[k] = {m->header.stamp, m->status};
                                                           rcv.notify_all();
                                                         }));
  ros::Publisher pub = nh.advertise<sensor_msgs::PointCloud2>(opts.input, 2);
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (pub.getNumSubscribers() < np && std::chrono::steady_clock::now() < until && ros::ok())
    ros::WallDuration(0.05).sleep();

  std::vector<Server> servers;
  std::vector<int> pids;
  for (const auto& prefix : opts.prefixes)
  {
    pids.push_back(nodePid(prefix + "/manager"));
    // The chain's steps are loaded one after the other: wait until the set stops growing.
    std::vector<std::string> found;
    for (int i = 0; i < 40; ++i)
    {
      const auto now_found = reconfigureServers(prefix);
      if (!now_found.empty() && now_found.size() == found.size()) break;
      found = now_found;
      ros::WallDuration(0.5).sleep();
    }
    for (const auto& ns : found)
    {
      Server s;
      if (!describe(ns, nh, s))
      {
        fail(ns + ": no parameter_descriptions");
        continue;
      }
      dynamic_reconfigure::Reconfigure srv;  // empty: answers the current configuration
      if (!callWithTimeout(ns + "/set_parameters", srv, opts.call_timeout_s))
      {
        fail(ns + ": set_parameters not answered");
        ++rep.unanswered_calls;
        continue;
      }
      s.current = srv.response.config;
      servers.push_back(s);
      rep.servers.push_back(ns);
    }
  }
  if (servers.empty()) return rep;

  // Valid frames meanwhile.
  std::atomic<bool> stop{false};
  std::atomic<std::size_t> sent{0};
  std::thread feeder(
      [&]
      {
        ros::WallRate rate(opts.rate_hz);
        for (std::size_t i = 0; !stop && ros::ok(); ++i)
        {
          sensor_msgs::PointCloud2 c = scene;
          c.header.stamp = ros::Time(1650000000, 0) + ros::Duration(double(i) / opts.rate_hz);
          pub.publish(c);
          ++sent;
          rate.sleep();
        }
      });

  std::mt19937 rng(opts.seed);
  auto uni = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  auto pick = [&](std::size_t n) { return std::uniform_int_distribution<std::size_t>(0, n - 1)(rng); };
  const double inf = std::numeric_limits<double>::infinity(), nan = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t call = 0; call < opts.calls && ros::ok(); ++call)
  {
    Server& s = servers[pick(servers.size())];
    dynamic_reconfigure::Reconfigure srv;
    std::map<std::string, double> out_of_range;  // name -> value sent
    std::ostringstream what;
    what << "#" << call << " " << s.ns << ":";
    const std::size_t n = pick(5) == 0 ? 2 + pick(3) : 1;
    for (std::size_t j = 0; j < n; ++j)
    {
      const Param& p = s.params[pick(s.params.size())];
      if (p.type == "bool")
      {
        dynamic_reconfigure::BoolParameter b;
        b.name = p.name;
        b.value = pick(2) == 1;
        srv.request.config.bools.push_back(b);
        what << " " << p.name << "=" << int(b.value);
        continue;
      }
      if (p.type == "str")
      {
        static const char* junk[] = {"", "x", "../../etc", "\xff\xfe", "a very long value"};
        dynamic_reconfigure::StrParameter sp;
        sp.name = p.name;
        sp.value = pick(6) == 0 ? std::string(10000, 'z') : junk[pick(5)];
        srv.request.config.strs.push_back(sp);
        what << " " << p.name << "='" << sp.value.substr(0, 20) << "'";
        continue;
      }
      const double lo = std::isfinite(p.min) ? p.min : -1e6, hi = std::isfinite(p.max) ? p.max : 1e6;
      double v = 0;
      switch (pick(12))
      {
        case 0:
        case 1:
        case 2:
          v = uni(lo, hi);
          break;
        case 3:
          v = p.min;
          break;
        case 4:
          v = p.max;
          break;
        case 5:
          v = lo - uni(1e-6, 1.0) * (1.0 + std::fabs(lo));
          break;
        case 6:
          v = hi + uni(1e-6, 1.0) * (1.0 + std::fabs(hi));
          break;
        case 7:
          v = p.type == "double" ? nan : double(INT_MIN);
          break;
        case 8:
          v = p.type == "double" ? (pick(2) ? inf : -inf) : double(INT_MAX);
          break;
        case 9:
          v = pick(2) ? 1e300 : -1e300;
          break;
        case 10:
          v = 0.0;
          break;
        default:  // just inside the range's ends
          v = pick(2) ? lo + (hi - lo) * 1e-9 : hi - (hi - lo) * 1e-9;
          break;
      }
      if (p.type == "int")
      {
        v = std::isfinite(v) ? std::round(std::max(std::min(v, double(INT_MAX)), double(INT_MIN))) : 0.0;
        dynamic_reconfigure::IntParameter ip;
        ip.name = p.name;
        ip.value = int(v);
        srv.request.config.ints.push_back(ip);
      }
      else
      {
        dynamic_reconfigure::DoubleParameter dp;
        dp.name = p.name;
        dp.value = v;
        srv.request.config.doubles.push_back(dp);
      }
      if (std::isnan(v) || v < p.min || v > p.max) out_of_range[p.name] = v;
      what << " " << p.name << "=" << v;
    }
    ++rep.calls;
    if (!callWithTimeout(s.ns + "/set_parameters", srv, opts.call_timeout_s))
    {
      ++rep.unanswered_calls;
      fail(what.str() + ": not answered within " + std::to_string(opts.call_timeout_s) + " s");
      for (std::size_t k = 0; k < np; ++k)
        if (pids[k] > 0 && ::kill(pids[k], 0) != 0) rep.crashed[k] = true;
      break;
    }
    const Config& got = srv.response.config;
    if (!out_of_range.empty())
    {
      ++rep.out_of_range;
      bool kept = true;
      for (const auto& [name, sent_value] : out_of_range)
      {
        const Param* p = findIn(s.params, name);
        double before = 0, after = 0;
        if (!p || !valueOf(s.current, *p, before) || !valueOf(got, *p, after)) continue;
        if (!sameValue(before, after))
        {
          kept = false;
          std::ostringstream f;
          f << what.str() << ": " << name << " out of range [" << p->min << ", " << p->max << "] became " << after
            << " (was " << before << ")";
          fail(f.str());
        }
      }
      if (kept)
        ++rep.refused;
      else
        ++rep.adopted_out_of_range;
    }
    else
    {
      bool all = true;
      for (const auto& d : srv.request.config.doubles)
      {
        const auto* a = findIn(got.doubles, d.name);
        all = all && a && sameValue(a->value, d.value);
      }
      for (const auto& i : srv.request.config.ints)
      {
        const auto* a = findIn(got.ints, i.name);
        all = all && a && a->value == i.value;
      }
      if (all) ++rep.accepted;
    }
    s.current = got;
    for (std::size_t k = 0; k < np; ++k)
      if (pids[k] > 0 && ::kill(pids[k], 0) != 0 && !rep.crashed[k])
      {
        rep.crashed[k] = true;
        fail(what.str() + ": " + opts.prefixes[k] + "/manager died");
      }
  }

  // The defaults back (all of a server's parameters in one call), then a frame answered "ok".
  for (auto& s : servers)
  {
    dynamic_reconfigure::Reconfigure srv;
    for (const auto& p : s.params)
    {
      if (p.type == "double")
      {
        dynamic_reconfigure::DoubleParameter d;
        d.name = p.name;
        d.value = p.dflt;
        srv.request.config.doubles.push_back(d);
      }
      else if (p.type == "int")
      {
        dynamic_reconfigure::IntParameter i;
        i.name = p.name;
        i.value = int(p.dflt);
        srv.request.config.ints.push_back(i);
      }
      else if (p.type == "bool")
      {
        dynamic_reconfigure::BoolParameter b;
        b.name = p.name;
        b.value = p.dflt_bool;
        srv.request.config.bools.push_back(b);
      }
      else
      {
        dynamic_reconfigure::StrParameter st;
        st.name = p.name;
        st.value = p.dflt_str;
        srv.request.config.strs.push_back(st);
      }
    }
    if (!callWithTimeout(s.ns + "/set_parameters", srv, opts.call_timeout_s))
    {
      ++rep.unanswered_calls;
      fail(s.ns + ": restoring the defaults not answered");
    }
  }
  // A frame published after the restore answered "ok" by each pipeline (frames of the fuzzed
  // configurations may still be in flight: wait for one stamped after the restore).
  const ros::Time restored = ros::Time(1650000000, 0) + ros::Duration(double(sent.load() + 1) / opts.rate_hz);
  {
    std::unique_lock<std::mutex> lock(rmutex);
    rcv.wait_for(lock, std::chrono::seconds(60),
                 [&]
                 {
                   for (std::size_t k = 0; k < np; ++k)
                     if (!(last[k].first > restored && last[k].second.rfind("ok", 0) == 0)) return false;
                   return true;
                 });
    for (std::size_t k = 0; k < np; ++k)
    {
      rep.answered_after[k] = last[k].first > restored && last[k].second.rfind("ok", 0) == 0;
      if (!rep.answered_after[k])
        fail(opts.prefixes[k] + ": no \"ok\" result after the defaults were restored (last status '" + last[k].second +
             "')");
      rep.results[k] = counts[k];
    }
  }
  stop = true;
  feeder.join();
  rep.frames_sent = sent;
  for (std::size_t k = 0; k < np; ++k)
    if (pids[k] <= 0 || ::kill(pids[k], 0) != 0)
    {
      if (!rep.crashed[k]) fail(opts.prefixes[k] + "/manager died");
      rep.crashed[k] = true;
    }
  return rep;
}

}  // namespace fuzz
}  // namespace tabletop
