// The short seeded parameter fuzz run (fuzz_params.test): ~calls random and extreme values through
// the set_parameters service of every reconfigure server of the chain's steps and the composite,
// while a valid scene flows; the managers never die, values out of range are refused, every call
// is answered and, with the defaults back, both pipelines answer "ok".
#include <gtest/gtest.h>

#include "cloud_mutator.h"
#include "param_fuzzer.h"

TEST(FuzzParams, RefusedOutOfRangeNoCrash)
{
  ros::NodeHandle nh, pnh("~");
  tabletop::fuzz::ParamFuzzOptions opts;
  int calls = 200, seed = 18;
  pnh.param("calls", calls, calls);
  pnh.param("seed", seed, seed);
  opts.calls = std::size_t(calls);
  opts.seed = uint32_t(seed);
  const auto seeds = tabletop::fuzz::makeCloudSeeds(opts.seed);
  sensor_msgs::PointCloud2 scene = seeds.clouds[0];
  scene.header.frame_id = "camera_rgb_optical_frame";
  const auto rep = tabletop::fuzz::runParamFuzz(nh, opts, scene);
  std::printf("%s\n", rep.summary().c_str());
  // The composite's sections and the chain's seven steps each have servers.
  std::size_t chain = 0, composite = 0;
  for (const auto& s : rep.servers) (s.rfind("/chain/", 0) == 0 ? chain : composite) += 1;
  EXPECT_GE(chain, 7u);
  EXPECT_GE(composite, 1u);
  EXPECT_EQ(rep.calls, opts.calls);
  EXPECT_GT(rep.out_of_range, 0u);
  EXPECT_EQ(rep.adopted_out_of_range, 0u);
  EXPECT_EQ(rep.refused, rep.out_of_range);
  EXPECT_EQ(rep.unanswered_calls, 0u);
  for (std::size_t k = 0; k < rep.crashed.size(); ++k)
  {
    EXPECT_FALSE(rep.crashed[k]) << opts.prefixes[k];
    EXPECT_TRUE(rep.answered_after[k]) << opts.prefixes[k];
    EXPECT_GT(rep.results[k], 0u) << opts.prefixes[k];
  }
  EXPECT_TRUE(rep.passed());
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_fuzz_params");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  const int rc = RUN_ALL_TESTS();
  ros::shutdown();
  return rc;
}
