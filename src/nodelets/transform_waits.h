/**
 * \file transform_waits.h
 * \brief TransformWaits: the frames of one TransformGate waiting for their transforms, answered in
 * the order they came (transform_gate.cpp is its one user).
 *
 * tf2's transformable requests say when a transform can be looked up; a one-shot wall timer per
 * frame ends its wait at the gate's timeout. Answers are delivered in arrival order on the
 * nodelet's callback queue (or straight to the caller when nothing earlier waits), so a frame whose
 * transform came early does not overtake one still waiting.
 */
#pragma once

#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <tf2/exceptions.h>
#include <tf2_eigen/tf2_eigen.h>

#include <boost/make_shared.hpp>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>

#include "nodelets/transform_gate.h"

namespace tabletop
{

namespace detail
{

/// A function as a callback of a ros::CallbackQueue.
class FunctionCallback : public ros::CallbackInterface
{
public:
  explicit FunctionCallback(std::function<void()> f) : f_(std::move(f)) {}
  CallResult call() override
  {
    f_();
    return Success;
  }

private:
  std::function<void()> f_;
};

// addTransformableRequest's answer for a stamp older than everything the buffer can still hold.
constexpr tf2::TransformableRequestHandle kNeverTransformable = 0xffffffffffffffffULL;

}  // namespace detail

/// The frames of one gate waiting for their transforms, answered in the order they came. Held by a
/// shared pointer: tf2's callbacks, the timeout timers and the posted deliveries hold weak ones, so
/// that none of them runs on a gate that is gone.
class TransformWaits : public std::enable_shared_from_this<TransformWaits>
{
public:
  TransformWaits(std::shared_ptr<TfListener> tf, const ros::NodeHandle& nh, double timeout_s)
      : tf_(std::move(tf)), nh_(nh), timeout_s_(timeout_s)
  {
    queue_ = nh_.getCallbackQueue() ? nh_.getCallbackQueue() : ros::getGlobalCallbackQueue();
  }

  void start()
  {
    std::weak_ptr<TransformWaits> weak = shared_from_this();
    callback_ = tf_->buffer.addTransformableCallback(
        [weak](tf2::TransformableRequestHandle request, const std::string&, const std::string&, ros::Time,
               tf2::TransformableResult result)
        {
          if (auto self = weak.lock()) self->onTransformable(request, result);
        });
  }

  /// Frames still waiting are forgotten (the nodelet is going away).
  void stop()
  {
    tf_->buffer.removeTransformableCallback(callback_);  // and every request made with it
    std::deque<std::shared_ptr<Entry>> forgotten;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (auto& entry : waiting_) entry->timer.stop();
      forgotten.swap(waiting_);
      by_request_.clear();
    }
    forgotten.clear();  // their answers' callbacks go, outside the lock
    queue_->removeByID(ownerId());
  }

  void wait(const std::string& target, const std::string& source, const ros::Time& stamp, TransformGate::Done done)
  {
    auto entry = std::make_shared<Entry>();
    entry->target = target;
    entry->source = source;
    entry->stamp = stamp;
    entry->done = std::move(done);
    std::unique_lock<std::mutex> lock(mutex_);
    // tf2 answers at once (0) when it can transform already (or target == source), and with
    // detail::kNeverTransformable when the stamp is older than the buffer can hold; else it calls back when the
    // transform arrives or can no longer arrive.
    // A frame of the old time line after a jump back: its transforms are no longer in the buffer.
    TfLookup old_line;
    if (target != source) old_line = lookupOldTimeLine(*entry);
    const tf2::TransformableRequestHandle request =
        target == source || old_line.ok ? 0 : tf_->buffer.addTransformableRequest(callback_, target, source, stamp);
    if (old_line.ok)
      resolve(*entry, std::move(old_line));
    else if (request == 0)
      resolve(*entry, lookup(*entry));
    else if (request == detail::kNeverTransformable)
      resolve(*entry, failure(*entry, "the stamp is older than the tf buffer holds (~tf_cache_time)"));
    else if (timeout_s_ <= 0.0)
    {
      tf_->buffer.cancelTransformableRequest(request);
      resolve(*entry, lookup(*entry));
    }
    else
    {
      entry->request = request;
      by_request_[request] = entry;
      std::weak_ptr<TransformWaits> weak = shared_from_this();
      std::weak_ptr<Entry> weak_entry = entry;
      entry->timer = nh_.createWallTimer(
          ros::WallDuration(timeout_s_),
          [weak, weak_entry](const ros::WallTimerEvent&)
          {
            auto self = weak.lock();
            auto e = weak_entry.lock();
            if (self && e) self->onTimeout(e);
          },
          true);
    }
    if (entry->resolved && waiting_.empty() && !posted_ && delivering_ == 0)
    {
      // Nothing earlier is waiting: answer in the caller, without a trip through the queue; then
      // the frames that were resolved meanwhile (a delivery pass that started meanwhile left them).
      ++delivering_;
      lock.unlock();
      entry->done(entry->result);
      lock.lock();
      drainLocked(lock);
      --delivering_;
      return;
    }
    waiting_.push_back(entry);
    if (waiting_.front()->resolved) postLocked();
  }

private:
  struct Entry
  {
    std::string target, source;
    ros::Time stamp;
    TransformGate::Done done;
    tf2::TransformableRequestHandle request = 0;
    ros::WallTimer timer;
    bool resolved = false;
    TfLookup result;
  };

  uint64_t ownerId() const { return reinterpret_cast<uint64_t>(this); }

  TfLookup lookup(const Entry& e)
  {
    TfLookup r;
    if (e.target == e.source)
    {
      r.ok = true;
      return r;
    }
    try
    {
      const tf2::BufferCore& core = tf_->buffer;
      r.transform = tf2::transformToEigen(core.lookupTransform(e.target, e.source, e.stamp));
      r.ok = true;
    }
    catch (const tf2::TransformException& ex)
    {
      r.why = ex.what();
      // Its transform may have come late, after the jump back that cleared the buffer.
      TfLookup old_line = lookupOldTimeLine(e);
      if (old_line.ok) return old_line;
    }
    return r;
  }

  TfLookup lookupOldTimeLine(const Entry& e)
  {
    TfLookup r;
    geometry_msgs::TransformStamped t;
    if (tf_->lookupOldTimeLine(e.target, e.source, e.stamp, t))
    {
      r.transform = tf2::transformToEigen(t);
      r.ok = true;
    }
    return r;
  }

  static TfLookup failure(const Entry&, const std::string& why)
  {
    TfLookup r;
    r.why = why;
    return r;
  }

  void resolve(Entry& e, TfLookup result)
  {
    e.result = std::move(result);
    e.resolved = true;
    e.timer.stop();
    e.timer = ros::WallTimer();
  }

  // tf2's listener thread, after it stored a transform (tf2 holds none of its locks here).
  void onTransformable(tf2::TransformableRequestHandle request, tf2::TransformableResult result)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = by_request_.find(request);
    if (it == by_request_.end()) return;  // timed out meanwhile
    const std::shared_ptr<Entry> entry = it->second;
    by_request_.erase(it);
    // The transform is read now, while the buffer has it (a clock jump clears the buffer).
    resolve(*entry, result == tf2::TransformAvailable
                        ? lookup(*entry)
                        : failure(*entry, "the stamp is older than the tf buffer holds (~tf_cache_time)"));
    if (!waiting_.empty() && waiting_.front()->resolved) postLocked();
  }

  // The nodelet's callback queue, ~tf_timeout after the frame came.
  void onTimeout(const std::shared_ptr<Entry>& entry)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (entry->resolved) return;
    tf_->buffer.cancelTransformableRequest(entry->request);
    by_request_.erase(entry->request);
    // A last look: a transform stored while the request was being made is not reported by tf2.
    TfLookup r = lookup(*entry);
    resolve(*entry, std::move(r));
    if (!waiting_.empty() && waiting_.front()->resolved) postLocked();
  }

  // The answers go out on the nodelet's callback queue, in order: one delivery pass at a time.
  void postLocked()
  {
    if (posted_) return;
    posted_ = true;
    std::weak_ptr<TransformWaits> weak = shared_from_this();
    queue_->addCallback(boost::make_shared<detail::FunctionCallback>(
                            [weak]
                            {
                              if (auto self = weak.lock()) self->deliver();
                            }),
                        ownerId());
  }

  // One delivery at a time: the queue may run passes on several threads (a manager's worker
  // threads), and two passes that each popped a frame would race to answer first. A pass that
  // finds another delivering leaves the frames to it: that one checks the front again, under the
  // lock, after every answer, and stops counting itself in the same hold as its last check.
  void deliver()
  {
    std::unique_lock<std::mutex> lock(mutex_);
    posted_ = false;
    if (delivering_ > 0) return;
    ++delivering_;
    drainLocked(lock);
    --delivering_;
  }

  // Answers the resolved frames at the front, in order (lock held; the caller counts itself in
  // delivering_).
  void drainLocked(std::unique_lock<std::mutex>& lock)
  {
    while (!waiting_.empty() && waiting_.front()->resolved)
    {
      const std::shared_ptr<Entry> entry = waiting_.front();
      waiting_.pop_front();
      lock.unlock();
      entry->done(entry->result);
      lock.lock();
    }
  }

  std::shared_ptr<TfListener> tf_;
  ros::NodeHandle nh_;
  ros::CallbackQueueInterface* queue_ = nullptr;
  double timeout_s_;
  tf2::TransformableCallbackHandle callback_ = 0;

  std::mutex mutex_;  // guards everything below
  std::deque<std::shared_ptr<Entry>> waiting_;
  std::map<tf2::TransformableRequestHandle, std::shared_ptr<Entry>> by_request_;
  bool posted_ = false;  // a delivery pass is on the queue
  int delivering_ = 0;   // deliveries running (at most one hands out answers)
};

}  // namespace tabletop
