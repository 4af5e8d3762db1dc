/**
 * \file eval.h
 * \brief The dataset evaluation loop behind `tabletop_eval` (and the mOSD accuracy test):
 * run the pipeline on every labelled PCD of a directory and score it with metrics.h.
 */
#pragma once

#include <tabletop_segmentation/params.h>
#include <tabletop_segmentation/pipeline.h>

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "tools/metrics.h"

namespace tabletop
{

/// \brief Result of one scene.
struct SceneResult
{
  std::string name;                  ///< file name without directory, e.g. "learn3.pcd"
  std::string category;              ///< mosdCategory(name)
  std::string error;                 ///< non-empty when the file could not be loaded (then nothing else is set)
  std::string status;                ///< the pipeline's status ("ok", "no table: ...")
  std::size_t objects = 0;           ///< objects the pipeline found
  SceneScore score;                  ///< segment level: every gt label its own segment (strict)
  SceneScore object_score;           ///< an object's parts matched as a whole count as one (EvalOptions::part_group)
  std::vector<StageTiming> timings;  ///< per stage, milliseconds
  double total_ms = 0.0;
  uint64_t labels_hash = 0;  ///< labelsHash() of the predicted labels
};

/// \brief Median and 95th percentile (nearest rank) of one stage's time over the scenes, milliseconds.
struct TimingSummary
{
  std::string name;  ///< stage name, or "total"
  double median_ms = 0.0;
  double p95_ms = 0.0;
};

/// \brief Micro-averaged totals of one category of scenes.
struct CategoryTotals
{
  std::string category;
  Totals totals;
};

/// \brief Everything tabletop_eval prints.
struct EvalReport
{
  std::vector<SceneResult> scenes;         ///< in evaluation order (failed loads included, with error set)
  Totals totals;                           ///< over the scenes that loaded (segment level, strict)
  Totals object_totals;                    ///< the same with an object's parts matched as a whole counting as one
  std::vector<CategoryTotals> categories;  ///< boxes, stacked boxes, occluded, cylinders, clutter, other: those present
  std::vector<TimingSummary> timings;      ///< per stage in pipeline order, then "total"
  std::size_t failed = 0;                  ///< scenes that could not be loaded
  std::size_t skipped_unlabelled = 0;      ///< .pcd files without a label field
  uint64_t labels_hash = 0;                ///< the scenes' labels_hash folded in order: same labels, same hash
};

/// \brief FNV-1a (64 bit) of the labels' little-endian bytes, continuing from `seed` (so scenes fold
/// in order). Identical labels give identical hashes; a change in any label changes it.
uint64_t labelsHash(const std::vector<uint32_t>& labels, uint64_t seed = 14695981039346656037ull);

/// \brief What evaluateDataset does besides the defaults.
struct EvalOptions
{
  std::size_t limit = 0;     ///< evaluate only the first N labelled scenes (0 = all)
  MetricOptions metric;      ///< segment conventions (mOSD's by default); its part_group is not used
  uint32_t part_group = 10;  ///< for object_score: gt labels equal after division are parts of one object (mOSD)
};

/// \brief mOSD learn-set category from a file name "learnN.pcd": 0-16 "boxes", 17-24 "stacked boxes",
/// 25-32 "occluded", 33-44 "cylinders"; a name starting "clutter" (generated clutter scenes,
/// `tabletop_make_scene --clutter`) "clutter"; anything else "other".
std::string mosdCategory(const std::string& file_name);

/// \brief Less-than on names that compares digit runs by value ("learn2" < "learn10").
bool naturalLess(const std::string& a, const std::string& b);

/// \brief The .pcd files of dir (not recursive), in natural name order; those without a `label`
/// field are left out (counted in *unlabelled if given). Throws CloudIoError if dir is not a readable
/// directory.
std::vector<std::string> listLabelledPcds(const std::string& dir, std::size_t* unlabelled = nullptr);

/// \brief Median and nearest-rank 95th percentile of values (0, 0 for none).
TimingSummary summarizeTimes(const std::string& name, std::vector<double> values);

/// \brief Runs the pipeline with params on every labelled scene of dir and scores it. on_scene (if set)
/// is called after each scene with its 0-based index and the number of scenes. Throws CloudIoError
/// when dir cannot be listed and InvalidParameter for invalid params; a scene that fails to load is
/// recorded with its error and the loop goes on.
EvalReport evaluateDataset(const std::string& dir, const PipelineParams& params, const EvalOptions& options = {},
                           const std::function<void(const SceneResult&, std::size_t, std::size_t)>& on_scene = {});

/// \brief evaluateDataset() of any step list.
EvalReport evaluateDataset(const std::string& dir, const StepList& steps, const EvalOptions& options = {},
                           const std::function<void(const SceneResult&, std::size_t, std::size_t)>& on_scene = {});

}  // namespace tabletop
