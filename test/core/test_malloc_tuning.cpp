// giveBackRetainedMemory() (src/common/malloc_tuning.h): with the large buffers kept mapped,
// what a frame far larger than the stream's freed stays resident until it is given back; the
// give-back returns it, does nothing when little is retained, and nothing unless
// keepLargeBuffersMapped() is in effect.
#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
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
