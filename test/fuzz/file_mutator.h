/**
 * \file file_mutator.h
 * \brief Seeded random mutations of valid PCD (ascii, binary, binary_compressed) and PLY (ascii,
 * binary) files, and a runner that feeds them to tabletop_segment and checks its contract: every
 * file gives a result (exit 0, labels written) or one line naming it (exit 1, nothing written),
 * within a time limit and an address-space limit, never a signal.
 */
#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace tabletop
{
namespace fuzz
{

/// \brief The valid files the mutations start from: one per format, name -> bytes.
struct Seeds
{
  std::vector<std::pair<std::string, std::string>> files;  ///< extension ("pcd" / "ply") and bytes
  std::vector<std::string> kinds;                          ///< e.g. "pcd binary_compressed"
};

/// \brief Writes a small generated scene (scene generator, seed, every `step`-th pixel) in the
/// five formats.
Seeds makeSeeds(uint32_t scene_seed, int step, const std::string& scratch_dir);

/// \brief One mutated file: its bytes, extension and what was done to it.
struct Mutant
{
  std::string ext, bytes, description;
};

/// \brief 1-3 random mutations of a random seed file: header tokens replaced by hostile numbers or
/// junk, header lines dropped or duplicated, binary_compressed sizes overwritten, truncation, byte
/// flips, garbage appended or inserted.
Mutant mutate(const Seeds& seeds, std::mt19937& rng);

/// \brief What became of one file.
struct Outcome
{
  std::string path, description;
  bool ok = false;      ///< the contract held
  std::string why;      ///< when not ok
  bool loaded = false;  ///< exit 0 side (a result)
};

/// \brief Totals of a run.
struct Report
{
  std::size_t files = 0, results = 0, refused = 0, failures = 0, batches = 0;
  double max_batch_s = 0.0;
  long max_rss_kb = 0;  ///< largest child peak RSS
  std::vector<Outcome> failed;
};

/// \brief Options of a run.
struct RunOptions
{
  std::string segment_exe;
  std::string work_dir;  ///< created if missing; files go to work_dir/in-*, outputs to work_dir/out-*
  std::size_t files = 300;
  std::size_t batch = 50;  ///< files per tabletop_segment process
  uint32_t seed = 1;
  double timeout_s = 120.0;      ///< per batch
  long address_space_mb = 3000;  ///< RLIMIT_AS of each child
  bool keep_failures = true;     ///< copy failing files to work_dir/failures
  long only_batch = -1;          ///< >= 0: run only that batch (the others are generated, not run): to replay one
};

/// \brief Generates opts.files mutants and runs them through tabletop_segment in batches (one
/// directory per batch); a batch that does not keep the contract (a signal, a timeout, a line that
/// is not "tabletop_segment: <file>: <reason>") is run again file by file to name the culprits.
Report run(const RunOptions& opts, void (*progress)(const Report&) = nullptr);

}  // namespace fuzz
}  // namespace tabletop
