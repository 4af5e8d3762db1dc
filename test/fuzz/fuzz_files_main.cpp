// tabletop_fuzz_files: seeded random mutations of valid PCD / PLY files fed to tabletop_segment
// (see file_mutator.h). The long run of the CLI's file fuzzing; test_fuzz_files runs a short one.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "file_mutator.h"

namespace
{

void usage()
{
  std::printf(
      "usage: tabletop_fuzz_files --segment PATH/tabletop_segment [--files N] [--seed S] [--batch B]\n"
      "       [--work DIR] [--timeout SECONDS] [--memory MB] [--only-batch K]\n"
      "  Writes N mutated .pcd/.ply files (default 10000) and runs tabletop_segment on them, B per process\n"
      "  (default 50), each process limited to MB of address space (default 3000) and SECONDS (default 120).\n"
      "  Every file must give a result (exit 0) or one line naming it (exit 1). Failing files are kept in\n"
      "  DIR/failures (default DIR: /tmp/tabletop_fuzz_files). Exit 0 when none failed, 1 otherwise.\n"
      "  --only-batch K runs only the K-th process's files (0-based; the same files as in the full run).\n");
}

void progress(const tabletop::fuzz::Report& r)
{
  std::printf("%zu files: %zu results, %zu refused, %zu failures, slowest batch %.1f s, peak RSS %ld MB\n", r.files,
              r.results, r.refused, r.failures, r.max_batch_s, r.max_rss_kb / 1024);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv)
{
  tabletop::fuzz::RunOptions o;
  o.files = 10000;
  o.work_dir = "/tmp/tabletop_fuzz_files";
  for (int i = 1; i < argc; ++i)
  {
    const std::string a = argv[i];
    auto value = [&]() -> std::string
    {
      if (i + 1 >= argc)
      {
        std::fprintf(stderr, "tabletop_fuzz_files: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--help" || a == "-h")
    {
      usage();
      return 0;
    }
    else if (a == "--segment")
      o.segment_exe = value();
    else if (a == "--files")
      o.files = std::strtoul(value().c_str(), nullptr, 10);
    else if (a == "--seed")
      o.seed = static_cast<uint32_t>(std::strtoul(value().c_str(), nullptr, 10));
    else if (a == "--batch")
      o.batch = std::max<std::size_t>(1, std::strtoul(value().c_str(), nullptr, 10));
    else if (a == "--work")
      o.work_dir = value();
    else if (a == "--timeout")
      o.timeout_s = std::atof(value().c_str());
    else if (a == "--only-batch")
      o.only_batch = std::atol(value().c_str());
    else if (a == "--memory")
      o.address_space_mb = std::atol(value().c_str());
    else
    {
      std::fprintf(stderr, "tabletop_fuzz_files: unknown option %s (see --help)\n", a.c_str());
      return 2;
    }
  }
  if (o.segment_exe.empty())
  {
#ifdef TABLETOP_SEGMENT_EXE
    o.segment_exe = TABLETOP_SEGMENT_EXE;
#else
    usage();
    return 2;
#endif
  }
  const tabletop::fuzz::Report r = tabletop::fuzz::run(o, progress);
  for (const auto& f : r.failed)
    std::printf("FAILED %s (%s): %s\n", f.path.c_str(), f.description.c_str(), f.why.c_str());
  std::printf(
      "done: %zu files, %zu results, %zu refused with one line, %zu failures (crash, hang or contract), "
      "%zu processes, slowest %.1f s, peak RSS %ld MB\n",
      r.files, r.results, r.refused, r.failures, r.batches, r.max_batch_s, r.max_rss_kb / 1024);
  return r.failures == 0 ? 0 : 1;
}
