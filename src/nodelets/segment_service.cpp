#include "nodelets/segment_service.h"

#include <tabletop_segmentation/params.h>

#include <chrono>
#include <cmath>
#include <cstdio>

namespace tabletop
{

void SegmentService::start(const ros::NodeHandle& pnh, const std::string& input_topic, Process process, HoldInput hold)
{
  pnh.param("segment_timeout", default_timeout_, default_timeout_);
  if (!(default_timeout_ > 0.0) || !std::isfinite(default_timeout_))
    throw InvalidParameter("~segment_timeout must be > 0 s, got " + std::to_string(default_timeout_));
  process_ = std::move(process);
  hold_ = std::move(hold);
  input_topic_ = input_topic;
  nh_ = std::make_unique<ros::NodeHandle>(pnh);
  nh_->setCallbackQueue(&queue_);
  server_ = nh_->advertiseService("segment", &SegmentService::serve, this);
  action_ = std::make_unique<actionlib::SimpleActionServer<tabletop_segmentation::FindObjectsAction>>(
      *nh_, "find_objects", [this](const auto& goal) { execute(goal); }, false);
  action_->registerPreemptCallback(
      [this]
      {
        {
          std::lock_guard<std::mutex> lock(mutex_);
          action_cancelled_ = true;
        }
        wake();
      });
  action_->start();
  // Two threads: a service request waiting for a cloud must not hold up the action's cancel.
  spinner_ = std::make_unique<ros::AsyncSpinner>(2, &queue_);
  spinner_->start();
}

void SegmentService::stop()
{
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  wake();
  server_.shutdown();
  if (action_) action_->shutdown();
  if (spinner_) spinner_->stop();
  spinner_.reset();
  action_.reset();
}

void SegmentService::wake()
{
  changed_.notify_all();
}

void SegmentService::onResult(const tabletop_segmentation::ObjectArrayConstPtr& result)
{
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (std::this_thread::get_id() == capture_thread_)
    {
      captured_ = result;
      return;
    }
    last_ = result;
    ++results_;
  }
  changed_.notify_all();
}

std::string SegmentService::checkTimeout(double timeout) const
{
  if (!std::isfinite(timeout) || timeout < 0.0)
    return "invalid request: timeout must be >= 0 s (0 = " + std::to_string(default_timeout_) + " s)";
  return "";
}

SegmentService::Outcome SegmentService::segmentGiven(const sensor_msgs::PointCloud2& cloud)
{
  Outcome out;
  const std::string why = refuse_given_.empty() ? checkPointCloud2(cloud) : refuse_given_;
  if (!why.empty())
  {
    out.status = "invalid request: " + why;
    return out;
  }
  auto msg = boost::make_shared<CloudMessage>();
  msg->header = cloud.header;
  msg->raw = boost::make_shared<sensor_msgs::PointCloud2>(cloud);
  std::lock_guard<std::mutex> one_at_a_time(process_mutex_);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    capture_thread_ = std::this_thread::get_id();
    captured_.reset();
  }
  process_(msg);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    capture_thread_ = std::thread::id();
    out.result.swap(captured_);
  }
  if (!out.result)
  {
    out.status = "no result: the cloud was dropped (no transform to ~target_frame or ~viewpoint_frame?)";
    return out;
  }
  out.success = true;
  out.status = out.result->status;
  return out;
}

SegmentService::Outcome SegmentService::waitNext(double timeout, const bool* cancelled)
{
  if (timeout <= 0.0) timeout = default_timeout_;
  uint64_t before = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    before = results_;
  }
  // hold_ runs outside mutex_: unsubscribing waits for a running input callback, which may be
  // waiting for mutex_ in onResult().
  {
    std::lock_guard<std::mutex> lock(hold_mutex_);
    if (waiting_++ == 0) hold_(true);
  }
  Outcome out;
  bool was_cancelled = false;
  {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait_for(lock, std::chrono::duration<double>(timeout),
                      [&] { return results_ != before || stopping_ || (cancelled && *cancelled); });
    if (results_ != before) out.result = last_;
    was_cancelled = cancelled && *cancelled;
  }
  {
    std::lock_guard<std::mutex> lock(hold_mutex_);
    if (--waiting_ == 0) hold_(false);
  }
  if (out.result)
  {
    out.success = true;
    out.status = out.result->status;
  }
  else if (was_cancelled)
    out.status = "cancelled";
  else
  {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3g", timeout);
    out.status = "timeout: no cloud on " + input_topic_ + " within " + buf + " s";
  }
  return out;
}

bool SegmentService::serve(tabletop_segmentation::Segment::Request& req, tabletop_segmentation::Segment::Response& res)
{
  const sensor_msgs::PointCloud2& cloud = req.cloud;
  const bool given = std::size_t(cloud.width) * cloud.height > 0 || !cloud.data.empty() || !cloud.fields.empty();
  Outcome out;
  out.status = checkTimeout(req.timeout);
  if (out.status.empty()) out = given ? segmentGiven(cloud) : waitNext(req.timeout);
  res.success = out.success;
  res.status = out.status;
  if (out.result)
    res.result = *out.result;
  else
  {
    res.result.header = cloud.header;
    res.result.status = out.status;
  }
  return true;
}

void SegmentService::execute(const tabletop_segmentation::FindObjectsGoalConstPtr& goal)
{
  {
    std::lock_guard<std::mutex> lock(mutex_);
    action_cancelled_ = action_->isPreemptRequested();  // a cancel may come before the execution starts
  }
  tabletop_segmentation::FindObjectsResult result;
  auto finish = [&](const Outcome& o, bool cancelled)
  {
    result.success = o.success;
    result.status = o.status;
    if (o.result)
      result.result = *o.result;
    else
    {
      result.result.header = goal->cloud.header;
      result.result.status = o.status;
    }
    if (cancelled)
      action_->setPreempted(result, o.status);
    else if (o.success)
      action_->setSucceeded(result, o.status);
    else
      action_->setAborted(result, o.status);
  };
  Outcome o;
  o.status = checkTimeout(goal->timeout);
  if (!o.status.empty()) return finish(o, false);
  const sensor_msgs::PointCloud2& cloud = goal->cloud;
  if (std::size_t(cloud.width) * cloud.height > 0 || !cloud.data.empty() || !cloud.fields.empty())
  {
    o = segmentGiven(cloud);
    if (o.success)
    {
      tabletop_segmentation::FindObjectsFeedback fb;
      fb.frames_done = 1;
      fb.result = *o.result;
      action_->publishFeedback(fb);
    }
    return finish(o, false);
  }
  const uint32_t frames = std::max<uint32_t>(1, goal->frames);
  Outcome last;
  for (uint32_t k = 0; k < frames; ++k)
  {
    o = waitNext(goal->timeout, &action_cancelled_);
    if (!o.success)
    {
      const bool cancelled = o.status == "cancelled";
      if (cancelled && last.success) o.result = last.result;  // what was found before the cancel
      return finish(o, cancelled);
    }
    tabletop_segmentation::FindObjectsFeedback fb;
    fb.frames_done = k + 1;
    fb.result = *o.result;
    action_->publishFeedback(fb);
    last = o;
    bool cancelled = false;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      cancelled = action_cancelled_;
    }
    if (cancelled && k + 1 < frames)
    {
      Outcome c = last;
      c.status = "cancelled";
      return finish(c, true);
    }
  }
  finish(last, false);
}

}  // namespace tabletop
