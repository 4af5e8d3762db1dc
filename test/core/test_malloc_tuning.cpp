// giveBackRetainedMemory() (src/common/malloc_tuning.h): with the large buffers kept mapped,
// what a frame far larger than the stream's freed stays resident until it is given back; the
// give-back returns it, does nothing when little is retained, and nothing unless
// keepLargeBuffersMapped() is in effect; and it returns what a manager's worker threads freed as
// well as what the main thread freed.
#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <cstring>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "common/malloc_tuning.h"

namespace
{

// The give-back looks at most ten times a second.
void nextCheck()
{
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
}

// A large frame's worth of buffers (1 MB each, touched), each followed by a small block that stays:
// once the buffers are freed, their memory sits in the middle of the heap, not at its top.
struct LargeFrame
{
  std::vector<char*> buffers, small;
  explicit LargeFrame(int mb)
  {
    for (int i = 0; i < mb; ++i)
    {
      buffers.push_back(static_cast<char*>(std::malloc(1 << 20)));
      std::memset(buffers.back(), 1, 1 << 20);
      small.push_back(static_cast<char*>(std::malloc(64)));
    }
  }
  void freeBuffers()
  {
    for (char* b : buffers) std::free(b);
    buffers.clear();
  }
  ~LargeFrame()
  {
    freeBuffers();
    for (char* s : small) std::free(s);
  }
};

}  // namespace

TEST(MallocTuning, GivesBackWhatALargeFrameLeftResident)
{
  // Not in effect: never trims.
  {
    LargeFrame f(200);
    f.freeBuffers();
    nextCheck();
    EXPECT_FALSE(tabletop::giveBackRetainedMemory());
  }
  tabletop::keepLargeBuffersMapped();
  nextCheck();
  EXPECT_FALSE(tabletop::giveBackRetainedMemory());  // the first check: little is free
  // A steady frame well under the budget: kept mapped.
  {
    LargeFrame f(32);
    f.freeBuffers();
    nextCheck();
    EXPECT_FALSE(tabletop::giveBackRetainedMemory());
  }
  // A frame of 300 MB: its buffers stay resident once freed, and are given back.
  LargeFrame f(300);
  f.freeBuffers();
  const long before_kb = tabletop::detail::residentKb();
  ASSERT_GT(before_kb, 0);
  nextCheck();
  EXPECT_TRUE(tabletop::giveBackRetainedMemory());
  const long after_kb = tabletop::detail::residentKb();
  EXPECT_LT(after_kb, before_kb - 200 * 1024) << before_kb << " kB before, " << after_kb << " kB after";
  // Nothing more to give back.
  nextCheck();
  EXPECT_FALSE(tabletop::giveBackRetainedMemory());
}

// A manager's frames are freed by its worker threads. With one arena for all threads
// (keepLargeBuffersMapped()), what they freed is given back whole, the free top of the heap
// included: a thread arena's top is one thing glibc's malloc_trim never returns.
TEST(MallocTuning, GivesBackWhatWorkerThreadsLeftResident)
{
  tabletop::keepLargeBuffersMapped();
  // The previous test gave back: the next give-back comes an interval later.
  std::this_thread::sleep_for(std::chrono::duration<double>(tabletop::kGiveBackIntervalS + 0.3));
  static constexpr int kThreads = 4, kMb = 30, kLastMb = 30;
  const long start_kb = tabletop::detail::residentKb();
  ASSERT_GT(start_kb, 0);
  std::vector<std::unique_ptr<LargeFrame>> frames(kThreads);
  std::vector<std::thread> workers;
  // Every thread holds its frame until all have theirs, as a manager's frames in flight overlap:
  // a thread that started after another had freed would reuse that thread's freed buffers, and how
  // much is left free would depend on how the threads were scheduled.
  std::mutex mutex;
  std::condition_variable all_allocated;
  int allocated = 0;
  for (int i = 0; i < kThreads; ++i)
    workers.emplace_back(
        [&, i]
        {
          frames[i] = std::make_unique<LargeFrame>(kMb);
          // The frame's last buffer has nothing after it: freed, it becomes the free top of the
          // heap it came from.
          char* last = static_cast<char*>(std::malloc(kLastMb << 20));
          std::memset(last, 1, kLastMb << 20);
          {
            std::unique_lock<std::mutex> lock(mutex);
            ++allocated;
            all_allocated.notify_all();
            all_allocated.wait(lock, [&] { return allocated == kThreads; });
          }
          std::free(last);
          frames[i]->freeBuffers();  // the small blocks stay, as a frame's results do
        });
  for (std::thread& w : workers) w.join();
  const long before_kb = tabletop::detail::residentKb();
  ASSERT_GT(before_kb, start_kb + kMb * 1024) << "the freed buffers are resident";
  nextCheck();
  EXPECT_TRUE(tabletop::giveBackRetainedMemory());
  const long after_kb = tabletop::detail::residentKb();
  // Every frame's buffers, freed between the small blocks that stay.
  EXPECT_GT(before_kb - after_kb, kThreads * kMb * 1024)
      << start_kb << " kB at the start, " << before_kb << " kB before the give-back, " << after_kb << " kB after";
  // All but a few MB (pages shared with the small blocks, the threads' caches), the last buffer
  // at the heap's top included.
  EXPECT_LT(after_kb, start_kb + 16 * 1024)
      << start_kb << " kB at the start, " << before_kb << " kB before the give-back, " << after_kb << " kB after";
}

// Free memory that shares its pages with small blocks in use cannot be given back. It must not
// hold up the give-back of a large frame that comes after it (as a back-off after give-backs that
// returned little would), nor cause a trim every interval.
TEST(MallocTuning, MemoryThatCannotBeGivenBackDoesNotHoldUpTheNext)
{
  tabletop::keepLargeBuffersMapped();
  std::this_thread::sleep_for(std::chrono::duration<double>(tabletop::kGiveBackIntervalS + 0.3));
  // 160 MB of 1 KB blocks, three of every four freed: each page keeps one block in use.
  constexpr int kBlocks = 160 * 1024;
  std::vector<char*> blocks(kBlocks);
  for (char*& b : blocks)
  {
    b = static_cast<char*>(std::malloc(1024));
    std::memset(b, 1, 1024);
  }
  // Whatever lies above the blocks stays in use: the freed frames below are not the heap's top.
  char* above = static_cast<char*>(std::malloc(64));
  for (int i = 0; i < kBlocks; ++i)
    if (i % 4 != 0)
    {
      std::free(blocks[i]);
      blocks[i] = nullptr;
    }
  const long pinned_kb = tabletop::detail::residentKb();
  nextCheck();
  EXPECT_TRUE(tabletop::giveBackRetainedMemory());  // over the budget: tried
  const long stuck_kb = tabletop::detail::residentKb();
  EXPECT_GT(stuck_kb, pinned_kb - 40 * 1024) << "the pinned pages stayed resident";
  // A large frame right after: given back one interval later.
  {
    LargeFrame f(150);
    f.freeBuffers();
  }
  const long before_kb = tabletop::detail::residentKb();
  ASSERT_GT(before_kb, stuck_kb + 100 * 1024);
  std::this_thread::sleep_for(std::chrono::duration<double>(tabletop::kGiveBackIntervalS + 0.3));
  EXPECT_TRUE(tabletop::giveBackRetainedMemory());
  const long after_kb = tabletop::detail::residentKb();
  EXPECT_LT(after_kb, before_kb - 120 * 1024) << before_kb << " kB before, " << after_kb << " kB after";
  // Nothing new: the pinned pages alone do not cause another trim.
  std::this_thread::sleep_for(std::chrono::duration<double>(tabletop::kGiveBackIntervalS + 0.3));
  EXPECT_FALSE(tabletop::giveBackRetainedMemory());
  for (char* b : blocks) std::free(b);
  std::free(above);
}
