#include "parallel.h"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#if defined(__linux__)
#include <pthread.h>
#include <sched.h>
#include <unistd.h>
#endif

namespace tabletop
{
namespace detail
{
namespace
{

constexpr int kMaxThreads = 64;

class Pool
{
public:
  ~Pool()
  {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    for (std::thread& t : helpers_) t.join();
  }

  /// false when another call holds the pool (the caller then runs its tasks itself).
  bool run(int threads, int tasks, const std::function<void(int)>& fn)
  {
    std::unique_lock<std::mutex> busy(busy_, std::try_to_lock);
    if (!busy.owns_lock()) return false;
    const int helpers = std::min(threads, tasks) - 1;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      while (static_cast<int>(helpers_.size()) < helpers)
      {
        helpers_.emplace_back([this, id = static_cast<int>(helpers_.size())] { loop(id); });
        steered_from_ = -1;  // a new helper has the caller's affinity
      }
      steerHelpers();
      fn_ = &fn;
      tasks_ = tasks;
      next_.store(0, std::memory_order_relaxed);
      requested_ = helpers;
      active_ = helpers;
      error_ = nullptr;
      ++generation_;
    }
    wake_.notify_all();
    work();
    std::unique_lock<std::mutex> lock(mutex_);
    done_.wait(lock, [this] { return active_ == 0; });
    fn_ = nullptr;
    if (error_) std::rethrow_exception(error_);
    return true;
  }

private:
  /// Keeps the helpers off the caller's CPU. Woken while the caller computes, a helper was often
  /// queued on the caller's own CPU (the scheduler's wake-affine choice; on this 2-CPU VM the other
  /// CPU, idle between 30 Hz frames, was passed over) and ran only when the caller had done most of
  /// the tasks, often milliseconds after the call; allowed every CPU of the process (its main
  /// thread's set) but the caller's, it starts at once. One affinity
  /// call per helper, and only when the caller's CPU changed since the last call.
  void steerHelpers()
  {
#if defined(__linux__)
    const int cpu = sched_getcpu();
    if (cpu < 0 || cpu == steered_from_ || helpers_.empty()) return;
    cpu_set_t allowed;
    CPU_ZERO(&allowed);
    if (sched_getaffinity(getpid(), sizeof allowed, &allowed) != 0 || CPU_COUNT(&allowed) < 2) return;
    CPU_CLR(cpu, &allowed);
    for (std::thread& t : helpers_) pthread_setaffinity_np(t.native_handle(), sizeof allowed, &allowed);
    steered_from_ = cpu;
#endif
  }

  void loop(int id)
  {
    uint64_t seen = 0;
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;)
    {
      // Helper `id` joins a call only when that call asked for at least id + 1 helpers.
      wake_.wait(lock, [&] { return stop_ || (generation_ != seen && id < requested_); });
      if (stop_) return;
      seen = generation_;
      lock.unlock();
      work();
      lock.lock();
      if (--active_ == 0) done_.notify_one();
    }
  }

  void work()
  {
    for (;;)
    {
      const int t = next_.fetch_add(1, std::memory_order_relaxed);
      if (t >= tasks_) return;
      try
      {
        (*fn_)(t);
      }
      catch (...)
      {
        std::lock_guard<std::mutex> lock(error_mutex_);
        if (!error_) error_ = std::current_exception();
      }
    }
  }

  std::mutex busy_;   // one call at a time
  std::mutex mutex_;  // guards the fields below, except next_
  std::mutex error_mutex_;
  std::condition_variable wake_, done_;
  std::vector<std::thread> helpers_;
  const std::function<void(int)>* fn_ = nullptr;
  int tasks_ = 0;
  int active_ = 0;
  int requested_ = 0;  // helpers asked to join the current call
  uint64_t generation_ = 0;
  bool stop_ = false;
  std::atomic<int> next_{0};
  std::exception_ptr error_;
  int steered_from_ = -1;  // the caller's CPU the helpers were last kept off
};

}  // namespace

int resolveThreads(int num_threads)
{
  if (num_threads > 0) return std::min(num_threads, kMaxThreads);
  const unsigned hw = std::thread::hardware_concurrency();
  return std::max(1, std::min(static_cast<int>(hw ? hw : 1), kMaxThreads));
}

void parallelFor(int threads, int tasks, const std::function<void(int)>& fn)
{
  threads = std::max(1, std::min(threads, kMaxThreads));
  if (tasks <= 0) return;
  if (threads > 1 && tasks > 1)
  {
    static Pool pool;
    if (pool.run(threads, tasks, fn)) return;
  }
  for (int t = 0; t < tasks; ++t) fn(t);
}

}  // namespace detail
}  // namespace tabletop
