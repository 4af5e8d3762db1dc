// A short seeded run of the CLI's file fuzzer (tabletop_fuzz_files is the long one): 300 mutated
// PCD / PLY files, each a result or one line naming it, no signal, no hang, bounded memory.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <set>

#include "file_mutator.h"

namespace
{

TEST(FuzzFiles, MutationsAreSeededAndVaried)
{
  const std::string dir =
      std::filesystem::temp_directory_path() / ("tabletop_fuzz_seeds_" + std::to_string(::getpid()));
  const auto seeds = tabletop::fuzz::makeSeeds(3, 8, dir);
  ASSERT_EQ(seeds.files.size(), 5u);
  std::mt19937 a(7), b(7);
  std::set<std::string> distinct;
  for (int i = 0; i < 50; ++i)
  {
    const auto ma = tabletop::fuzz::mutate(seeds, a), mb = tabletop::fuzz::mutate(seeds, b);
    EXPECT_EQ(ma.bytes, mb.bytes);  // the same seed, the same files
    EXPECT_EQ(ma.description, mb.description);
    distinct.insert(ma.bytes);
  }
  EXPECT_GT(distinct.size(), 40u);
  std::filesystem::remove_all(dir);
}

TEST(FuzzFiles, ShortSeededRunKeepsTheContract)
{
  tabletop::fuzz::RunOptions o;
  o.segment_exe = TABLETOP_SEGMENT_EXE;
  o.work_dir = std::filesystem::temp_directory_path() / ("tabletop_fuzz_files_" + std::to_string(::getpid()));
  o.files = 300;
  o.batch = 50;
  o.seed = 18;
  o.timeout_s = 240;
  o.address_space_mb = 3000;
  const auto r = tabletop::fuzz::run(o);
  for (const auto& f : r.failed) ADD_FAILURE() << f.path << " (" << f.description << "): " << f.why;
  EXPECT_EQ(r.files, 300u);
  EXPECT_EQ(r.failures, 0u);
  EXPECT_EQ(r.results + r.refused, 300u);
  EXPECT_GT(r.refused, 100u);  // the mutations mostly break the files
  EXPECT_GT(r.results, 5u);    // and some leave them readable
  std::filesystem::remove_all(o.work_dir);
}

}  // namespace
