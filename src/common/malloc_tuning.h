/**
 * \file malloc_tuning.h
 * \brief keepLargeBuffersMapped(): keeps large per-frame buffers mapped between frames;
 * giveBackRetainedMemory(): gives back what a rare large frame left mapped.
 *
 * glibc returns every freed block above its mmap threshold (128 KiB at start, raised dynamically
 * only up to the largest block freed so far, per arena) to the kernel, so each 640x480 frame's
 * buffers are mapped and page-faulted in again on the next frame, which costs more than the
 * pipeline's own work on them.
 * Process-wide, so it is the program's choice (a tool's main(), or a nodelet's
 * ~keep_buffers_mapped), never the core library's. Costs address space that stays mapped after a
 * peak.
 */
#pragma once

#include <malloc.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <mutex>

namespace tabletop
{

namespace detail
{

struct RetainedMemory
{
  std::atomic<bool> armed{false};         ///< keepLargeBuffersMapped() was called
  std::atomic<int64_t> last_check_ns{0};  ///< steady clock (ns since boot)
  std::mutex mutex;
  long outside_heap_kb = -1;  ///< resident set not in the heaps (code, stacks): the least measured
  double interval_s = 0.0;    ///< between give-backs: longer while they give back little
  std::chrono::steady_clock::time_point last_trim{};
};

inline RetainedMemory& retainedMemory()
{
  static RetainedMemory r;
  return r;
}

/// The process's resident set in kB (/proc/self/statm), or -1.
inline long residentKb()
{
  std::FILE* f = std::fopen("/proc/self/statm", "r");
  if (!f) return -1;
  long size = 0, resident = -1;
  if (std::fscanf(f, "%ld %ld", &size, &resident) != 2) resident = -1;
  std::fclose(f);
  return resident < 0 ? -1 : resident * (sysconf(_SC_PAGESIZE) / 1024);
}

}  // namespace detail

inline void keepLargeBuffersMapped()
{
  mallopt(M_MMAP_THRESHOLD, 512 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
  mallopt(M_TOP_PAD, 64 << 20);
  // At most two heaps: each of a manager's worker threads would otherwise get its own arena that
  // keeps its own copy of the frame buffers, and RSS grows in steps as the frames wander between
  // threads; two keep it flat. Only takes effect for
  // threads that have not allocated yet; MALLOC_ARENA_MAX=2 in the environment covers them all.
  mallopt(M_ARENA_MAX, 2);
  detail::retainedMemory().armed = true;
}

/// Free heap memory a process that keeps large buffers mapped may hold resident before
/// giveBackRetainedMemory() trims: above what a steady 640x480 stream keeps mapped between frames,
/// far below what one 1280x960 frame leaves behind.
constexpr long kRetainedBudgetKb = 96 * 1024;
/// At most one give-back per this many seconds, so a stream whose every frame is that large pays
/// the trim and the page faults after it once per interval, not once per frame; doubled (up to
/// kGiveBackMaxIntervalS) after a give-back that returned less than half the budget (what is left
/// is then resident for another reason: arena tops, stacks), so a trim that cannot help is rare.
constexpr double kGiveBackIntervalS = 5.0;
constexpr double kGiveBackMaxIntervalS = 80.0;

/**
 * \brief Where a frame starts: once keepLargeBuffersMapped() is in effect, gives the free pages
 * of the heaps back to the kernel (malloc_trim) when more than kRetainedBudgetKb of the resident
 * set is neither in use by malloc's callers nor outside the heaps. Returns whether it trimmed.
 *
 * With the trim threshold raised, nothing freed is ever returned: a rare frame far larger than
 * the stream's (a 1280x960 cloud in a 640x480 stream) leaves its buffers' pages resident, and
 * the heaps' fragments left by mixed frame sizes add up, so the resident set of a manager that
 * sees such frames grows in steps towards the thresholds (hundreds of MB) while the memory in use
 * stays small. Giving back the free pages after such a frame keeps the resident set bounded; the
 * next frame faults its own buffers in again once. Cheap when nothing is to be done (a clock read,
 * at most ten /proc reads a second); callers on several threads: one checks, the others go on.
 */
inline bool giveBackRetainedMemory()
{
  detail::RetainedMemory& r = detail::retainedMemory();
  if (!r.armed.load(std::memory_order_relaxed)) return false;
  const auto now = std::chrono::steady_clock::now();
  const int64_t now_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(now.time_since_epoch()).count();
  if (now_ns - r.last_check_ns.load(std::memory_order_relaxed) < 100000000) return false;
  std::unique_lock<std::mutex> lock(r.mutex, std::try_to_lock);
  if (!lock.owns_lock()) return false;
  r.last_check_ns = now_ns;
  // Resident but free: the resident set less what is in use (mallinfo2) less what lies outside
  // the heaps (the least measured, at the first check or after a give-back: a measure after a
  // give-back that left some free pages resident must not raise the bound).
  auto in_use_kb = []
  {
    const struct mallinfo2 m = mallinfo2();
    return long((m.uordblks + m.hblkhd) / 1024);
  };
  const long kb = detail::residentKb();
  if (kb < 0) return false;
  const long used_kb = in_use_kb();
  if (r.outside_heap_kb < 0) r.outside_heap_kb = kb - used_kb;
  if (kb - used_kb - r.outside_heap_kb <= kRetainedBudgetKb) return false;
  if (r.last_trim != std::chrono::steady_clock::time_point{} &&
      std::chrono::duration<double>(now - r.last_trim).count() < r.interval_s)
    return false;
  malloc_trim(0);
  r.last_trim = std::chrono::steady_clock::now();
  const long after_kb = detail::residentKb();
  r.outside_heap_kb = std::min(r.outside_heap_kb, after_kb - in_use_kb());
  r.interval_s = kb - after_kb < kRetainedBudgetKb / 2
                     ? std::min(2.0 * std::max(r.interval_s, kGiveBackIntervalS), kGiveBackMaxIntervalS)
                     : kGiveBackIntervalS;
  return true;
}

}  // namespace tabletop
