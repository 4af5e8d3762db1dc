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
  long stuck_kb = 0;          ///< free but resident after the last give-back (pages shared with blocks in use)
  std::chrono::steady_clock::time_point last_trim{};
  std::atomic<uint64_t> give_backs{0};  ///< malloc_trim calls made by giveBackRetainedMemory()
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
  // One heap for every thread. Each of a manager's worker threads would otherwise get an arena of
  // its own that keeps its own copy of the frame buffers, so RSS grows in steps as the frames
  // wander between threads; and the free top of a thread arena's heap (up to 64 MB) is never
  // returned, since malloc_trim trims only the main arena's top. With one arena, a give-back
  // returns every free page that no block in use shares. Only takes effect for threads that have
  // not allocated yet; MALLOC_ARENA_MAX=1 in the environment covers them all.
  mallopt(M_ARENA_MAX, 1);
  detail::retainedMemory().armed = true;
}

/// Free heap memory a process that keeps large buffers mapped may hold resident before
/// giveBackRetainedMemory() trims: above what a steady 640x480 stream keeps mapped between frames
/// (a few frames' 10 MB buffers), below what one 1280x960 frame leaves behind. It bounds how far the
/// resident set can swing over a stream of mixed frames, so it is kept near the steady need.
constexpr long kRetainedBudgetKb = 48 * 1024;
/// At most one give-back per this many seconds, so a stream whose every frame is that large pays
/// the trim and the page faults after it once per interval, not once per frame.
constexpr double kGiveBackIntervalS = 5.0;

/**
 * \brief Where a frame starts: once keepLargeBuffersMapped() is in effect, gives the free pages
 * of the heaps back to the kernel (malloc_trim) when more than kRetainedBudgetKb of the resident
 * set is neither in use by malloc's callers, nor outside the heaps, nor free memory that the last
 * give-back could not return. Returns whether it trimmed.
 *
 * With the trim threshold raised, nothing freed is ever returned: a rare frame far larger than
 * the stream's (a 1280x960 cloud in a 640x480 stream) leaves its buffers' pages resident, and
 * the heaps' fragments left by mixed frame sizes add up, so the resident set of a manager that
 * sees such frames grows in steps towards the thresholds (hundreds of MB) while the memory in use
 * stays small. Giving back the free pages after such a frame keeps the resident set bounded; the
 * next frame faults its own buffers in again once.
 *
 * Not all free memory can be given back: a page that also holds a block in use stays resident
 * (small blocks left between a large frame's buffers), nor, were there thread arenas, the free
 * top of one's last heap (malloc_trim trims only the main arena's top: why keepLargeBuffersMapped()
 * allows one arena). What a give-back left resident is measured
 * after it and not counted against the budget until the next give-back measures again, so such
 * pages neither cause a trim every interval nor delay the give-back of a later large frame's
 * buffers (backing off after trims that returned little would keep those resident for as long
 * as the back-off, and over a long mixed stream the resident set would creep up). Cheap when
 * nothing is to be done (a clock read, at most ten /proc reads a second); callers on several
 * threads: one checks, the others go on.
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
  const long free_kb = kb - used_kb - r.outside_heap_kb;
  // Pages that stayed resident after the last give-back and are in use again since are no longer
  // free: what is stuck is at most what is free now.
  r.stuck_kb = std::max(0L, std::min(r.stuck_kb, free_kb));
  if (free_kb - r.stuck_kb <= kRetainedBudgetKb) return false;
  if (r.last_trim != std::chrono::steady_clock::time_point{} &&
      std::chrono::duration<double>(now - r.last_trim).count() < kGiveBackIntervalS)
    return false;
  malloc_trim(0);
  ++r.give_backs;
  r.last_trim = std::chrono::steady_clock::now();
  const long after_kb = detail::residentKb();
  const long after_used_kb = in_use_kb();
  r.outside_heap_kb = std::min(r.outside_heap_kb, after_kb - after_used_kb);
  r.stuck_kb = std::max(0L, after_kb - after_used_kb - r.outside_heap_kb);
  return true;
}

/// What the process's memory is made of, for its diagnostics: a manager's resident set should
/// stay flat over a long stream while the heap's use follows the frames in flight.
struct HeapUsage
{
  long resident_kb = -1;    ///< the whole process (code and libraries included)
  long in_use_kb = -1;      ///< allocated by malloc's callers
  long free_kb = -1;        ///< free in the heaps, resident or not
  uint64_t give_backs = 0;  ///< by giveBackRetainedMemory()
};

inline HeapUsage heapUsage()
{
  HeapUsage u;
  u.resident_kb = detail::residentKb();
  const struct mallinfo2 m = mallinfo2();
  u.in_use_kb = long((m.uordblks + m.hblkhd) / 1024);
  u.free_kb = long(m.fordblks / 1024);
  u.give_backs = detail::retainedMemory().give_backs.load(std::memory_order_relaxed);
  return u;
}

}  // namespace tabletop
