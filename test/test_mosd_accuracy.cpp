// Accuracy of the default pipeline on the mOSD learn set, through the same loop as tabletop_eval.
// Skips when the data set is absent (it is not part of the repository).
#include <gtest/gtest.h>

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

TEST(MosdAccuracy, DefaultConfigOnLearnSet)
{
  const std::string dir = mosdDir();
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec))
    GTEST_SKIP() << "mOSD learn set not found at " << dir << " (set TABLETOP_MOSD_DIR)";

  const tabletop::EvalReport rep = tabletop::evaluateDataset(
      dir, tabletop::PipelineParams(), tabletop::EvalOptions(),
      [](const tabletop::SceneResult& r, std::size_t i, std::size_t n)
      {
        if (r.error.empty())
          std::printf("[%zu/%zu] %s: %s\n", i + 1, n, r.name.c_str(), tabletop::formatCounts(r.score).c_str());
      });
  ASSERT_GT(rep.scenes.size(), 0u) << "no labelled scenes in " << dir;
  EXPECT_EQ(rep.failed, 0u) << "scenes that could not be loaded";
  std::printf("overall (%zu scenes): %s\n", rep.totals.scenes, tabletop::formatCounts(rep.totals).c_str());
  for (const auto& c : rep.categories)
    std::printf("  %s: F1 %.3f (%zu scenes)\n", c.category.c_str(), c.totals.f1(), c.totals.scenes);

  std::printf("an object's parts merged counting as that object: %s\n",
              tabletop::formatCounts(rep.object_totals).c_str());
  // Segment level: every ground-truth label a segment of its own.
  EXPECT_GE(rep.totals.f1(), 0.93) << tabletop::formatCounts(rep.totals);
  EXPECT_LE(rep.totals.under_segmented, 8u) << tabletop::formatCounts(rep.totals);
  // mOSD's labels 20-29 are the parts of one object: a predicted object that merges them (a pot
  // and its handles) is that object (issue 20's targets).
  EXPECT_GE(rep.object_totals.f1(), 0.96) << tabletop::formatCounts(rep.object_totals);
  EXPECT_LE(rep.object_totals.under_segmented, 3u) << tabletop::formatCounts(rep.object_totals);
  EXPECT_LE(rep.totals.tablePercent(), 1.0) << tabletop::formatCounts(rep.totals);
  // Every predicted label of the 45 learn scenes, folded in order: a change of any label fails here.
  // The default list gave the fixed pipeline's labels exactly (137adf78512fba2c at 8e220ff); the
  // seed-independent plane search with its next-plane fallback then moved them to this value. A
  // change that moves labels on purpose sets the new value from tabletop_eval's "labels hash" line.
  if (rep.scenes.size() == 45) EXPECT_EQ(rep.labels_hash, 0x8d97c04aaf8416d6ull) << "the default list's labels changed";
}

}  // namespace
