// The message fuzzer's mutator on its own (no ROS master): stamps shifted at the edges of what a
// ros::Time holds stay inside it (the long run's fuzzer once died there, 'Time is out of dual
// 32-bit range', when a stamp put at the largest time was then moved far ahead), and a seeded
// stream is made without an exception, with valid and invalid messages in it.
#include <gtest/gtest.h>

#include "cloud_mutator.h"

using tabletop::fuzz::Expect;

TEST(CloudMutator, ShiftedStampStaysInsideRosTime)
{
  const ros::Time edges[] = {
      ros::Time(0, 0),           ros::Time(0, 1),           ros::Time(1, 0),         ros::Time(4294967295u, 999999999u),
      ros::Time(4294967295u, 0), ros::Time(2147483647u, 0), ros::Time(1700000000, 0)};
  const double shifts[] = {-1e9, -1000.0, -0.001, 0.0, 0.001, 3600.0, 1e6, 1e12};
  for (const ros::Time& t : edges)
    for (double s : shifts)
    {
      ros::Time out;
      ASSERT_NO_THROW(out = tabletop::fuzz::shiftedStamp(t, s)) << t << " + " << s;
      // Moved the way asked, or held at the edge it would pass.
      if (s > 0)
      {
        EXPECT_GE(out.toSec(), std::min(t.toSec(), 4294967295.0) - 1e-6) << t << " + " << s;
      }
      if (s < 0)
      {
        EXPECT_LE(out.toSec(), t.toSec() + 1e-6) << t << " + " << s;
      }
      ASSERT_NO_THROW((void)(out + ros::Duration(0.0)));
    }
  EXPECT_EQ(tabletop::fuzz::shiftedStamp(ros::Time(4294967295u, 999999999u), 1e6).sec, 4294967295u);
  EXPECT_EQ(tabletop::fuzz::shiftedStamp(ros::Time(0, 1), -1000.0), ros::Time(0, 0));
  EXPECT_NEAR(tabletop::fuzz::shiftedStamp(ros::Time(1700000000, 0), -1.5).toSec(), 1699999998.5, 1e-6);
}

TEST(CloudMutator, SeededStreamIsMadeWithoutException)
{
  const tabletop::fuzz::CloudSeeds seeds = tabletop::fuzz::makeCloudSeeds(1);
  std::mt19937 rng(18);
  std::size_t valid = 0, invalid = 0;
  for (std::size_t i = 0; i < 3000; ++i)
  {
    tabletop::fuzz::CloudMutant m;
    ASSERT_NO_THROW(m = tabletop::fuzz::mutateCloud(seeds, rng, i)) << "message " << i;
    valid += m.expect == Expect::Valid;
    invalid += m.expect == Expect::Invalid;
  }
  EXPECT_GT(valid, 3000u / 4);
  EXPECT_GT(invalid, 3000u / 10);
}
