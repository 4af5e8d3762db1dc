/**
 * \file time_jumps.h
 * \brief The clock-jump rule shared by TransformGate and SyncedInputs, and the window in which the
 * synchronisers still serve a frame of the old time line (after a backwards jump, e.g. a looping bag).
 */
#pragma once

#include <ros/time.h>

namespace tabletop
{

/// \brief The clock-jump rule every frame-aware piece shares (TransformGate, the synchronisers of
/// the chain): the clock jumped back when ros::Time::now() is earlier than at the previous check
/// (a looping bag with use_sim_time; a wall clock set back). Not thread-safe: guard it.
class BackwardsClock
{
public:
  /// \brief Records `now`; true when it is earlier than the previously recorded time, with that
  /// time in `from`. The first call never reports a jump.
  bool jumped(const ros::Time& now, ros::Time& from)
  {
    if (last_.isZero() || now >= last_)
    {
      last_ = now;
      return false;
    }
    from = last_;
    last_ = now;
    return true;
  }

private:
  ros::Time last_;
};

/// \brief After a backwards jump, which stamps still belong to the old time line (the rule of the
/// chain's synchronisers; tf has no such window, see doc/frames.md): for 2 s (wall) after the jump, a stamp later
/// than the clock by more than half the jump (a frame in flight at the jump, e.g. the last one of a
/// bag loop, arriving after the process saw the new clock). Not thread-safe: guard it.
class OldTimeLine
{
public:
  /// \brief Opens the window for the jump from `from` back to `to`.
  void begin(const ros::Time& from, const ros::Time& to)
  {
    half_ = ros::Duration((from - to).toSec() / 2.0);
    middle_ = to + half_;
    until_ = ros::WallTime::now() + ros::WallDuration(2.0);
    open_ = true;
  }
  /// \brief True while the window is open (it closes 2 s after begin()).
  bool open()
  {
    if (open_ && ros::WallTime::now() > until_) open_ = false;
    return open_;
  }
  /// \brief True when the window is open and `stamp` is later than `now` by more than half the jump.
  bool contains(const ros::Time& stamp, const ros::Time& now) { return open() && stamp > now + half_; }
  /// \brief The middle of the last jump: at the jump, stamps up to it were the new time line's.
  const ros::Time& middle() const { return middle_; }

private:
  ros::Duration half_;
  ros::Time middle_;
  ros::WallTime until_;
  bool open_ = false;
};

}  // namespace tabletop
