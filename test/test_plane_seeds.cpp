// The table must not depend on the RANSAC seed: on the mOSD learn set every scene keeps its table
// for every plane seed, and F1 stays within 0.01 of seed 0's. Skips when the data set is absent.
//
// By default a short set of seeds runs (0 and the seeds that once lost a table: 12, 22, plus 5).
// The full sweep is its own slow command: TABLETOP_PLANE_SEEDS=30 test_plane_seeds (seeds 0..30).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "tools/eval.h"

#ifndef TABLETOP_DEFAULT_MOSD_DIR
#error "TABLETOP_DEFAULT_MOSD_DIR must be defined"
#endif

namespace
{

std::string mosdDir()
{
  const char* env = std::getenv("TABLETOP_MOSD_DIR");
  return env && *env ? std::string(env) : std::string(TABLETOP_DEFAULT_MOSD_DIR);
}

std::vector<int> seeds()
{
  const char* env = std::getenv("TABLETOP_PLANE_SEEDS");
  if (!env || !*env) return {0, 5, 12, 22};
  std::vector<int> s;
  for (int i = 0; i <= std::max(0, std::atoi(env)); ++i) s.push_back(i);
  return s;
}

/// A scene keeps its table when a table is found and the objects are not the table: no more than
/// 1 % of the table's points labelled as object, and at most one matched object fewer than seed 0.
std::string lostTable(const tabletop::SceneResult& r, const tabletop::SceneResult& ref)
{
  if (!r.error.empty()) return "not loaded: " + r.error;
  if (r.status.rfind("no table", 0) == 0) return r.status;
  if (r.score.tablePercent() > 1.0) return "table as object " + std::to_string(r.score.tablePercent()) + " %";
  if (r.score.matches + 1 < ref.score.matches)
    return "matches " + std::to_string(r.score.matches) + ", seed 0 " + std::to_string(ref.score.matches);
  return "";
}

TEST(PlaneSeeds, EveryLearnSceneKeepsItsTable)
{
  const std::string dir = mosdDir();
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec))
    GTEST_SKIP() << "mOSD learn set not found at " << dir << " (set TABLETOP_MOSD_DIR)";

  tabletop::EvalReport ref;
  for (int seed : seeds())
  {
    tabletop::PipelineParams params;
    params.plane.seed = seed;
    const tabletop::EvalReport rep = tabletop::evaluateDataset(dir, params);
    ASSERT_GT(rep.scenes.size(), 0u) << "no labelled scenes in " << dir;
    std::printf("seed %d: %s\n", seed, tabletop::formatCounts(rep.totals).c_str());
    if (seed == 0)
    {
      ref = rep;
      continue;
    }
    ASSERT_EQ(rep.scenes.size(), ref.scenes.size());
    for (std::size_t i = 0; i < rep.scenes.size(); ++i)
    {
      const std::string why = lostTable(rep.scenes[i], ref.scenes[i]);
      EXPECT_TRUE(why.empty()) << "seed " << seed << ", " << rep.scenes[i].name << ": " << why;
    }
    EXPECT_NEAR(rep.totals.f1(), ref.totals.f1(), 0.01) << "seed " << seed;
  }
}

}  // namespace
