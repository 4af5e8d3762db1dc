/**
 * \file synced_inputs.h
 * \brief SyncedInputs: a stage's inputs matched by stamp, reset when the clock jumps back.
 */
#pragma once

#include <diagnostic_updater/diagnostic_updater.h>
#include <message_filters/sync_policies/approximate_time.h>
#include <message_filters/sync_policies/exact_time.h>
#include <message_filters/synchronizer.h>
#include <ros/ros.h>

#include <algorithm>
#include <array>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "nodelets/time_jumps.h"

namespace tabletop
{
/// \brief Inputs synchronised by stamp (ExactTime, or ApproximateTime with ~approximate_sync),
/// reset when the clock jumps back. Use it as SyncedInputs2 / SyncedInputs3.
///
/// Each input has its own subscriber whose callback first applies the clock-jump rule of
/// TransformGate (BackwardsClock: ros::Time::now() earlier than at the previous message, e.g. a
/// looping bag) and then hands the message to the synchronizer itself (Synchronizer::add<i>).
/// On a jump the synchronizer is rebuilt, so every queue is empty (otherwise messages of the old
/// time line, stamped later than every new one, stay queued: ExactTime then evicts the new,
/// earlier-stamped frames first; in sync_reset_*.test neither policy answered the frames after the
/// jump without the reset). One warning names the jump and the
/// inputs, the resets are counted in the diagnostics task "<nodelet>: sync" (published with
/// the private namespace's name). Messages that arrived in the last 2 s (wall) but were not yet
/// delivered, stamped nearer the new time than the old one, are handed to the new synchronizer
/// again: they belong to the new time line but may arrive before this process sees the new clock
/// (tf2_ros's listener has no such rule; the gate needs none, see doc/frames.md). The old synchronizer
/// is kept for the messages of the old time line (OldTimeLine: for 2 s, stamped later than the
/// clock by more than half the jump): a frame still in flight through the chain at the jump (the last frame of a bag
/// loop) completes there instead of being lost, and only sets wholly of the old time line are delivered from it.
///
/// The synchronizer's callback runs inside add<i>() under the class's mutex, as it runs under the
/// policy's own mutex anyway: one frame at a time per stage.
template <class... M>
class SyncedInputs
{
public:
  static constexpr std::size_t N = sizeof...(M);
  using Callback = std::function<void(const boost::shared_ptr<const M>&...)>;

  SyncedInputs() = default;
  SyncedInputs(const SyncedInputs&) = delete;
  SyncedInputs& operator=(const SyncedInputs&) = delete;
  ~SyncedInputs()
  {
    diagnostics_timer_.stop();
    stop();
  }

  /// \brief Subscribes to `topics` (relative to `nh`) with `queue_size`, and calls `cb` for every
  /// set of messages with matching stamps.
  void start(ros::NodeHandle& nh, const std::array<std::string, N>& topics, int queue_size, bool approximate,
             Callback cb)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    callback_ = std::move(cb);
    queue_size_ = std::max(1, queue_size);
    approximate_ = approximate;
    name_ = nh.getNamespace();
    topics_.clear();
    for (const auto& t : topics) topics_.push_back(nh.resolveName(t));
    rebuildLocked();
    subscribeAll(nh, topics, std::index_sequence_for<M...>());
    if (!updater_)
    {
      updater_ = std::make_unique<diagnostic_updater::Updater>(nh, nh, name_);
      updater_->setHardwareID("none");
      updater_->add("sync", this, &SyncedInputs::report);
      diagnostics_timer_ =
          nh.createWallTimer(ros::WallDuration(1.0), [this](const ros::WallTimerEvent&) { updater_->force_update(); });
    }
  }

  /// \brief Unsubscribes and drops every queued message (the reset count is kept).
  void stop()
  {
    for (auto& sub : subs_) sub.shutdown();
    std::lock_guard<std::mutex> lock(mutex_);
    exact_.reset();
    approximate_sync_.reset();
    previous_exact_.reset();
    previous_approximate_.reset();
    clearRecentLocked(std::index_sequence_for<M...>());
  }

  /// \brief Times the synchronizer was rebuilt because the clock jumped back.
  uint64_t resetCount() const { return resets_; }

  /// \brief Diagnostics task: policy, resets, sets delivered. Takes no lock: mutex_ is held while a
  /// frame is processed, and diagnostics must not wait on a frame.
  void report(diagnostic_updater::DiagnosticStatusWrapper& stat)
  {
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "ok");
    stat.add("policy", approximate_.load() ? std::string("approximate time") : std::string("exact time"));
    stat.add("messages received", received_.load());
    stat.add("sets delivered", delivered_.load());
    stat.add("synchronizer resets (clock jumped back)", resets_.load());
    stat.add("messages handed again after a reset", replayed_.load());
    stat.add("sets of the old time line delivered after a reset", previous_delivered_.load());
  }

private:
  using Exact = message_filters::sync_policies::ExactTime<M...>;
  using Approximate = message_filters::sync_policies::ApproximateTime<M...>;
  template <std::size_t I>
  using MessageI = std::tuple_element_t<I, std::tuple<M...>>;
  template <class T>
  using Recent = std::deque<std::pair<ros::WallTime, ros::MessageEvent<const T>>>;

  template <std::size_t... I>
  void subscribeAll(ros::NodeHandle& nh, const std::array<std::string, N>& topics, std::index_sequence<I...>)
  {
    (void)std::initializer_list<int>{
        (subs_[I] =
             nh.subscribe<MessageI<I>>(topics[I], static_cast<uint32_t>(queue_size_),
                                       boost::function<void(const ros::MessageEvent<const MessageI<I>>&)>(
                                           [this](const ros::MessageEvent<const MessageI<I>>& e) { onMessage<I>(e); })),
         0)...};
  }

  template <std::size_t I>
  void onMessage(const ros::MessageEvent<const MessageI<I>>& event)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    // Read under the lock: a callback that waited on it (a frame is processed under it) would
    // otherwise carry a time older than the one recorded meanwhile, i.e. a false jump back.
    const ros::Time now = ros::Time::now();
    if (!exact_ && !approximate_sync_) return;  // stopped
    ++received_;                                // (a test waits on it: the message reached the synchronizer)
    ros::Time from;
    if (clock_.jumped(now, from)) resetLocked(from, now);
    const ros::WallTime wall = ros::WallTime::now();
    if (previous_exact_ || previous_approximate_)
    {
      if (!old_line_.open())
      {
        previous_exact_.reset();
        previous_approximate_.reset();
      }
      else if (event.getMessage() &&
               old_line_.contains(ros::message_traits::TimeStamp<MessageI<I>>::value(*event.getMessage()), now))
      {
        // Of the old time line: completes a frame that was in flight at the jump.
        adding_to_previous_ = true;
        if (previous_exact_)
          previous_exact_->template add<I>(event);
        else
          previous_approximate_->template add<I>(event);
        adding_to_previous_ = false;
        return;
      }
    }
    auto& recent = std::get<I>(recent_);
    recent.emplace_back(wall, event);
    while (!recent.empty() &&
           (recent.size() > static_cast<std::size_t>(queue_size_) || (wall - recent.front().first).toSec() > 2.0))
      recent.pop_front();
    addLocked<I>(event);
  }

  template <std::size_t I>
  void addLocked(const ros::MessageEvent<const MessageI<I>>& event)
  {
    if (exact_)
      exact_->template add<I>(event);
    else if (approximate_sync_)
      approximate_sync_->template add<I>(event);
  }

  void rebuildLocked()
  {
    exact_.reset();
    approximate_sync_.reset();
    if (approximate_)
    {
      approximate_sync_ = std::make_unique<message_filters::Synchronizer<Approximate>>(Approximate(queue_size_));
      approximate_sync_->registerCallback(&SyncedInputs::deliver, this);
    }
    else
    {
      exact_ = std::make_unique<message_filters::Synchronizer<Exact>>(Exact(queue_size_));
      exact_->registerCallback(&SyncedInputs::deliver, this);
    }
  }

  void resetLocked(const ros::Time& from, const ros::Time& to)
  {
    old_line_.begin(from, to);
    const ros::Time middle = old_line_.middle();
    // The old synchronizer keeps the old time line's queued messages for the frames in flight.
    previous_exact_ = std::move(exact_);
    previous_approximate_ = std::move(approximate_sync_);
    rebuildLocked();
    ++resets_;
    // The messages of the new time line that came before this process saw the new clock.
    std::size_t kept = 0;
    replayLocked(middle, kept, std::index_sequence_for<M...>());
    replayed_ += kept;
    std::string inputs;
    for (const auto& t : topics_) inputs += (inputs.empty() ? "" : ", ") + t;
    ROS_WARN_STREAM(name_ << ": clock jumped back from " << from << " to " << to << " (" << (from - to).toSec()
                          << " s): synchronizer of " << inputs << " reset (queues emptied), " << kept
                          << " message(s) of the new time line kept");
  }

  template <std::size_t... I>
  void replayLocked(const ros::Time& middle, std::size_t& kept, std::index_sequence<I...>)
  {
    (void)std::initializer_list<int>{(replayOneLocked<I>(middle, kept), 0)...};
  }

  template <std::size_t I>
  void replayOneLocked(const ros::Time& middle, std::size_t& kept)
  {
    Recent<MessageI<I>> recent;
    recent.swap(std::get<I>(recent_));
    for (const auto& entry : recent)
      if (entry.second.getMessage() &&
          ros::message_traits::TimeStamp<MessageI<I>>::value(*entry.second.getMessage()) <= middle)
      {
        std::get<I>(recent_).push_back(entry);
        addLocked<I>(entry.second);
        ++kept;
      }
  }

  template <std::size_t... I>
  void clearRecentLocked(std::index_sequence<I...>)
  {
    (void)std::initializer_list<int>{(std::get<I>(recent_).clear(), 0)...};
  }

  /// Called by the synchronizer (inside add<i>, mutex_ held): the delivered messages are no longer
  /// candidates to hand again after a reset.
  void deliver(const boost::shared_ptr<const M>&... msgs)
  {
    // From the old synchronizer only sets wholly of the old time line (the new time line's
    // messages it still holds were handed to the new one: they are delivered from there).
    if (adding_to_previous_)
    {
      bool old_line = true;
      (void)std::initializer_list<int>{
          (old_line = old_line && msgs && ros::message_traits::TimeStamp<M>::value(*msgs) > old_line_.middle(), 0)...};
      if (!old_line) return;
      ++previous_delivered_;
    }
    ++delivered_;
    forgetDelivered(std::index_sequence_for<M...>(), msgs...);
    if (callback_) callback_(msgs...);
  }

  template <std::size_t... I>
  void forgetDelivered(std::index_sequence<I...>, const boost::shared_ptr<const M>&... msgs)
  {
    (void)std::initializer_list<int>{(forgetOne<I>(msgs), 0)...};
  }

  template <std::size_t I>
  void forgetOne(const boost::shared_ptr<const MessageI<I>>& msg)
  {
    auto& recent = std::get<I>(recent_);
    // Everything up to the delivered message is consumed or dropped by the policy.
    for (auto it = recent.begin(); it != recent.end(); ++it)
      if (it->second.getMessage() == msg)
      {
        recent.erase(recent.begin(), it + 1);
        break;
      }
  }

  mutable std::mutex mutex_;  // guards everything below; held while the synchronizer runs
  std::array<ros::Subscriber, N> subs_;
  std::unique_ptr<message_filters::Synchronizer<Exact>> exact_;
  std::unique_ptr<message_filters::Synchronizer<Approximate>> approximate_sync_;
  std::tuple<Recent<M>...> recent_;
  Callback callback_;
  int queue_size_ = 5;
  std::atomic<bool> approximate_{false};  // atomics: read by report() without mutex_
  std::string name_;
  std::vector<std::string> topics_;
  BackwardsClock clock_;
  std::atomic<uint64_t> resets_{0}, delivered_{0}, replayed_{0}, previous_delivered_{0}, received_{0};
  // After a jump: the old synchronizer, for the old time line's messages (OldTimeLine).
  std::unique_ptr<message_filters::Synchronizer<Exact>> previous_exact_;
  std::unique_ptr<message_filters::Synchronizer<Approximate>> previous_approximate_;
  OldTimeLine old_line_;
  bool adding_to_previous_ = false;  // inside previous_*->add (the callback is deliver either way)
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  ros::WallTimer diagnostics_timer_;
};

/// \brief Two inputs synchronised by stamp and reset on a backwards clock jump (see SyncedInputs).
template <class M1, class M2>
class SyncedInputs2 : public SyncedInputs<M1, M2>
{
public:
  /// \brief Subscribes to topic1 and topic2 (relative to `nh`).
  void start(ros::NodeHandle& nh, const std::string& topic1, const std::string& topic2, int queue_size,
             bool approximate, typename SyncedInputs<M1, M2>::Callback cb)
  {
    SyncedInputs<M1, M2>::start(nh, {topic1, topic2}, queue_size, approximate, std::move(cb));
  }
};

/// \brief Three inputs synchronised by stamp and reset on a backwards clock jump (see SyncedInputs).
template <class M1, class M2, class M3>
class SyncedInputs3 : public SyncedInputs<M1, M2, M3>
{
public:
  /// \brief Subscribes to topic1, topic2 and topic3 (relative to `nh`).
  void start(ros::NodeHandle& nh, const std::string& topic1, const std::string& topic2, const std::string& topic3,
             int queue_size, bool approximate, typename SyncedInputs<M1, M2, M3>::Callback cb)
  {
    SyncedInputs<M1, M2, M3>::start(nh, {topic1, topic2, topic3}, queue_size, approximate, std::move(cb));
  }
};

}  // namespace tabletop
