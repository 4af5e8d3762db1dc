/**
 * \file frame_queue.h
 * \brief FrameQueue: a stage's input queue that counts every frame it drops, and works its frames
 * off on its own thread.
 *
 * roscpp's subscriber queue drops its oldest message without a trace when it is full, and it fills
 * whenever the stage's callback is busy with a frame (a nodelet's callbacks run one at a time): a
 * slow frame in a 30 Hz stream lost the frames behind it, and nothing said so. Here the subscriber
 * callback only hands the frame to this queue (a mutex, no work), so roscpp's queue is emptied as
 * fast as the manager's threads run; the frames are processed in order, one at a time, on the
 * queue's thread. When `capacity` frames wait, the oldest is dropped and counted, as "superseded"
 * with a capacity of 1 (the latest frame wins) and as "queue full while busy" otherwise.
 */
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <utility>

namespace tabletop
{

template <class T>
class FrameQueue
{
public:
  using Handler = std::function<void(const T&)>;

  FrameQueue() = default;
  FrameQueue(const FrameQueue&) = delete;
  FrameQueue& operator=(const FrameQueue&) = delete;
  ~FrameQueue() { stop(); }

  /// \brief Starts the thread (once; later calls only change nothing).
  void start(std::size_t capacity, Handler handler)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (thread_.joinable()) return;
    capacity_ = std::max<std::size_t>(capacity, 1);
    handler_ = std::move(handler);
    stopping_ = false;
    thread_ = std::thread([this] { run(); });
  }

  /// \brief Queues a frame; true when an older one was dropped to make room.
  bool push(T item)
  {
    bool dropped = false;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++in_;
      if (stopping_)
      {
        ++dropped_stopped_;
        return false;
      }
      if (items_.size() >= capacity_)
      {
        items_.pop_front();
        ++dropped_;
        dropped = true;
      }
      items_.push_back(std::move(item));
    }
    cv_.notify_one();
    return dropped;
  }

  /// \brief Ends the thread after the frame in hand; the frames still waiting are dropped (counted).
  void stop()
  {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stopping_ = true;
      dropped_stopped_ += items_.size();
      items_.clear();
    }
    cv_.notify_all();
    if (thread_.joinable() && thread_.get_id() != std::this_thread::get_id()) thread_.join();
  }

  struct Counts
  {
    uint64_t in = 0;               ///< frames handed to the queue
    uint64_t done = 0;             ///< frames the handler finished
    uint64_t dropped = 0;          ///< dropped to make room (queue full while busy / superseded)
    uint64_t dropped_stopped = 0;  ///< waiting (or arriving) when the queue stopped
    uint64_t waiting = 0;          ///< in the queue now
    bool busy = false;             ///< a frame in hand now
    std::size_t capacity = 1;
  };
  /// \brief The counters (a mutex held for a copy: never waits on a frame being processed).
  Counts counts() const
  {
    std::lock_guard<std::mutex> lock(mutex_);
    Counts c;
    c.in = in_;
    c.done = done_;
    c.dropped = dropped_;
    c.dropped_stopped = dropped_stopped_;
    c.waiting = items_.size();
    c.busy = busy_;
    c.capacity = capacity_;
    return c;
  }

private:
  void run()
  {
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;)
    {
      cv_.wait(lock, [this] { return stopping_ || !items_.empty(); });
      if (stopping_) return;
      T item = std::move(items_.front());
      items_.pop_front();
      busy_ = true;
      lock.unlock();
      handler_(item);
      item = T();  // released before the next wait, not held while idle
      lock.lock();
      busy_ = false;
      ++done_;
    }
  }

  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<T> items_;
  std::size_t capacity_ = 1;
  Handler handler_;
  bool stopping_ = false, busy_ = false;
  uint64_t in_ = 0, done_ = 0, dropped_ = 0, dropped_stopped_ = 0;
  std::thread thread_;
};

}  // namespace tabletop
