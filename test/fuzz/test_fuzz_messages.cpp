// The short seeded message fuzz run (fuzz_messages.test): ~messages messages with seed ~seed
// through the chain and the composite; no crash, no hang, every frame answered with its own
// header, bad layouts refused and valid frames answered "ok".
#include <gtest/gtest.h>

#include "message_fuzzer.h"

TEST(FuzzMessages, EveryFrameAnsweredNoCrash)
{
  ros::NodeHandle nh, pnh("~");
  tabletop::fuzz::MessageFuzzOptions opts;
  int messages = 300, seed = 18;
  pnh.param("messages", messages, messages);
  pnh.param("seed", seed, seed);
  opts.messages = std::size_t(messages);
  opts.seed = uint32_t(seed);
  const auto rep = tabletop::fuzz::runMessageFuzz(nh, opts);
  std::printf("%s\n", rep.summary().c_str());
  EXPECT_EQ(rep.sent, opts.messages);
  EXPECT_EQ(rep.fuzzer_errors, 0u);
  EXPECT_GT(rep.valid, 0u);
  EXPECT_GT(rep.invalid, 0u);
  ASSERT_EQ(rep.pipelines.size(), 2u);
  for (const auto& p : rep.pipelines)
  {
    EXPECT_FALSE(p.crashed) << p.prefix;
    EXPECT_FALSE(p.hung) << p.prefix;
    EXPECT_EQ(p.missing, 0u) << p.prefix;
    EXPECT_EQ(p.answered, rep.sent) << p.prefix;
    EXPECT_EQ(p.broken_promise, 0u) << p.prefix;
  }
  EXPECT_TRUE(rep.passed());
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_fuzz_messages");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  const int rc = RUN_ALL_TESTS();
  ros::shutdown();
  return rc;
}
