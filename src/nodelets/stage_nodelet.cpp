#include "nodelets/stage_nodelet.h"

#include <tabletop_segmentation/CloudAddress.h>

#include <map>

#include "common/malloc_tuning.h"

namespace tabletop
{

void FrameStats::received()
{
  // Before the frame's work, what earlier frames far larger than the stream's left resident is
  // given back (malloc_tuning.h): with the buffers kept mapped it never would be.
  const bool given_back = giveBackRetainedMemory();
  std::lock_guard<std::mutex> lock(mutex_);
  ++received_;
  if (given_back) ++given_back_;
}

void FrameStats::processed(double ms, bool bad)
{
  std::lock_guard<std::mutex> lock(mutex_);
  ++processed_;
  if (bad) ++bad_;
  last_ms_ = ms;
  total_ms_ += ms;
  max_ms_ = std::max(max_ms_, ms);
}

void FrameStats::report(diagnostic_updater::DiagnosticStatusWrapper& stat)
{
  std::lock_guard<std::mutex> lock(mutex_);
  const ros::WallTime now = ros::WallTime::now();
  double rate = 0.0;
  if (!last_report_.isZero() && now > last_report_)
    rate = double(received_ - received_at_last_report_) / (now - last_report_).toSec();
  last_report_ = now;
  received_at_last_report_ = received_;
  // Frames that arrived but never produced a result (e.g. no partner with the same stamp).
  const uint64_t dropped = received_ > processed_ ? received_ - processed_ : 0;
  if (bad_ > 0)
    stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "some frames had bad input (answered with empty results)");
  else
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "ok");
  stat.add("input rate (Hz)", rate);
  stat.add("frames received", received_);
  stat.add("frames processed", processed_);
  stat.add("frames dropped (no result)", dropped);
  stat.add("frames with bad input", bad_);
  stat.add("processing time last (ms)", last_ms_);
  stat.add("processing time mean (ms)", processed_ ? total_ms_ / double(processed_) : 0.0);
  stat.add("processing time max (ms)", max_ms_);
  stat.add("memory given back before a frame (malloc_trim)", given_back_);
}

StageNodelet::~StageNodelet() = default;

void StageNodelet::holdInput(bool on)
{
  boost::mutex::scoped_lock lock(connection_mutex_);
  input_held_ = on;
  bool listened = !lazy_;
  for (const auto& pub : publishers_) listened = listened || pub.getNumSubscribers() > 0;
  if (on && connection_status_ != nodelet_topic_tools::SUBSCRIBED)
  {
    subscribe();
    connection_status_ = nodelet_topic_tools::SUBSCRIBED;
  }
  else if (!on && !listened && connection_status_ == nodelet_topic_tools::SUBSCRIBED)
  {
    unsubscribe();
    connection_status_ = nodelet_topic_tools::NOT_SUBSCRIBED;
  }
}

void StageNodelet::connectionCallback(const ros::SingleSubscriberPublisher& pub)
{
  {
    boost::mutex::scoped_lock lock(connection_mutex_);
    if (input_held_) return;  // subscribed until the waiting request ends (holdInput(false) decides then)
  }
  NodeletLazy::connectionCallback(pub);
}

void StageNodelet::onInit()
{
  NodeletLazy::onInit();

  // Everything that can be wrong with the configuration is checked before anything is started, so
  // a refused nodelet leaves nothing behind (the manager unloads it and keeps running).
  std::string point_type;
  pnh_->param<std::string>("point_type", point_type, "auto");
  if (!parseLayoutRequest(point_type, layout_request_))
    refuse(pnh_->resolveName("point_type") + " = '" + point_type + "' is not one of auto, xyz, xyzrgb, xyzi");
  pnh_->param("approximate_sync", approximate_sync_, false);
  pnh_->param("queue_size", queue_size_, 5);
  if (queue_size_ < 1) refuse(pnh_->resolveName("queue_size") + " = " + std::to_string(queue_size_) + " must be >= 1");
  pnh_->param("debug_addresses", debug_addresses_, false);
  bool keep_mapped = true;  // the namespace's keep_buffers_mapped (one switch for the chain), then ~keep_buffers_mapped
  nh_->param("keep_buffers_mapped", keep_mapped, true);
  pnh_->param("keep_buffers_mapped", keep_mapped, keep_mapped);
  if (keep_mapped)
  {
    // Once per process (the manager), whoever of our nodelets loads first: see malloc_tuning.h.
    static std::once_flag once;
    std::call_once(once,
                   [this]
                   {
                     keepLargeBuffersMapped();
                     NODELET_INFO(
                         "keeping large buffers mapped in this manager (glibc mmap/trim thresholds raised; "
                         "~keep_buffers_mapped:=false to keep glibc's defaults)");
                   });
  }
  try
  {
    initParams();
  }
  catch (const std::exception& e)
  {
    refuse(e.what());
  }

  for (auto& start : starters_) start();
  starters_.clear();
  if (debug_addresses_) address_pub_ = pnh_->advertise<tabletop_segmentation::CloudAddress>("debug/addresses", 100);
  advertiseOutputs();

  updater_ = std::make_unique<diagnostic_updater::Updater>(*nh_, *pnh_, getName());
  updater_->setHardwareID("none");
  updater_->add("frames", &stats_, &FrameStats::report);
  addInputDiagnostics(*updater_);
  // The manager's memory (the process's, the same in each of its stages): what a long run or a
  // soak watches for growth.
  updater_->add("memory",
                [](diagnostic_updater::DiagnosticStatusWrapper& stat)
                {
                  const HeapUsage u = heapUsage();
                  stat.summaryf(diagnostic_msgs::DiagnosticStatus::OK,
                                "manager: %.1f MB resident, %.1f MB of heap in use", u.resident_kb / 1024.0,
                                u.in_use_kb / 1024.0);
                  stat.add("resident kB", u.resident_kb);
                  stat.add("heap in use kB", u.in_use_kb);
                  stat.add("heap free kB", u.free_kb);
                  stat.add("memory given back", u.give_backs);
                });
  addDiagnostics(*updater_);
  // Wall time: under use_sim_time the counts must still be reported when a bag pauses or ends.
  diagnostics_timer_ = pnh_->createWallTimer(ros::WallDuration(1.0), &StageNodelet::updateDiagnostics, this);

  onInitPostProcess();
}

void StageNodelet::refuse(const std::string& why)
{
  NODELET_FATAL("invalid configuration, nodelet not loaded: %s", why.c_str());
  // NodeletLazy::onInit() started a wall timer on this nodelet's callback queue; the manager
  // destroys that queue before the nodelet when init throws, so the timer must go first.
  timer_ever_subscribed_.stop();
  timer_ever_subscribed_ = ros::WallTimer();
  starters_.clear();
  throw InvalidParameter(why);
}

void StageNodelet::updateDiagnostics(const ros::WallTimerEvent&)
{
  if (updater_) updater_->force_update();
}

bool StageNodelet::resolveInput(const CloudMessage& msg, AnyCloud& out, const char* input_name)
{
  const std::string why = resolveCloud(msg, layout_request_, out);
  if (why.empty()) return true;
  warnFrame(std::string("bad ") + input_name + ": " + why);
  return false;
}

void StageNodelet::warnFrame(const std::string& why)
{
  // One warning per 5 s per kind of reason (the text up to the first digit or parenthesis), so a
  // stream of bad frames does not flood the log but a new kind of problem is still reported.
  // The reasons name the message's fields and frames, which a hostile stream varies without end:
  // the table of kinds is emptied when it is full, so it stays bounded (a few warnings more).
  static const double period = 5.0;
  static const std::size_t max_kinds = 256;
  const std::string kind = why.substr(0, std::min<std::size_t>(why.find_first_of("0123456789("), 120));
  const ros::WallTime now = ros::WallTime::now();
  static std::mutex mutex;
  static std::map<std::pair<const void*, std::string>, ros::WallTime> last;
  {
    std::lock_guard<std::mutex> lock(mutex);
    if (last.size() >= max_kinds && last.count({this, kind}) == 0) last.clear();
    auto& t = last[{this, kind}];
    if (!t.isZero() && (now - t).toSec() < period) return;
    t = now;
  }
  NODELET_WARN("%s (publishing an empty result)", why.c_str());
}

void StageNodelet::publishAddress(const CloudMessage& msg, bool input)
{
  if (!debug_addresses_) return;
  tabletop_segmentation::CloudAddress a;
  a.header = msg.header;
  a.direction = input ? "input" : "output";
  a.cloud_address = msg.cloudAddress();
  a.serialized = msg.raw != nullptr;
  address_pub_.publish(a);
}

}  // namespace tabletop
