// tabletop_eval: runs the pipeline on every labelled PCD of a directory and prints accuracy and timing.
#include <tabletop_segmentation/params.h>

#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string>

#include "tools/cloud_io.h"
#include "tools/eval.h"
#include "tools/pipeline_options.h"

namespace
{

const char* const kTool = "tabletop_eval";

void usage(std::ostream& os)
{
  os << "usage: " << kTool
     << " DATASET_DIR [--pipeline FILE.yaml | --steps A,B,C] [--config FILE.yaml] [--set STEP.PARAM=VALUE ...]\n"
        "       [--csv OUT.csv] [--limit N] [--verbose]\n"
        "  Runs the pipeline on every .pcd of DATASET_DIR that has a `label` field (natural name order:\n"
        "  learn2 before learn10) and scores it against that ground truth (labels >= 20 are object\n"
        "  segments, 1..9 table; segments under 100 points ignored; match at IoU >= 0.5).\n"
        "  Prints per scene and overall: precision, recall, F1 (micro-averaged over scenes), over- and\n"
        "  under-segmented counts, % of table points labelled as object, F1 per mOSD category (files\n"
        "  clutter*.pcd, from tabletop_make_scene --clutter: category clutter), and the median and p95\n"
        "  time of each stage and of the whole. --csv writes one row per scene.\n"
        "  Overall also a second time with the parts of one object merged counting as that object\n"
        "  (mOSD: labels 20-29 are the parts of one object, 30-39 of the next; a predicted segment may\n"
        "  match a part or the union of an object's parts, see src/tools/metrics.h).\n"
        "  --verbose also lists, per scene, the missed / unmatched / split / merged segment labels.\n"
        "  The pipeline:\n"
     << tabletop::PipelineOptions::help()
     << "  Exit: 0 ok, 1 no labelled scene or a scene could not be loaded, 2 usage, directory or config error.\n";
}

std::string csvField(const std::string& s)
{
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string labelList(const std::vector<uint32_t>& v)
{
  std::string s;
  for (uint32_t l : v) s += (s.empty() ? "" : " ") + std::to_string(l);
  return "[" + s + "]";
}

std::string csvReport(const tabletop::EvalReport& rep)
{
  std::ostringstream os;
  os << "scene,category,status,objects,gt_segments,pred_segments,matches,precision,recall,f1,over_segmented,"
        "under_segmented,table_points,table_as_object,table_as_object_pct";
  for (const auto& t : rep.timings) os << "," << t.name << "_ms";
  os << "\n";
  char buf[64];
  for (const auto& r : rep.scenes)
  {
    const auto& s = r.score;
    os << csvField(r.name) << "," << csvField(r.category) << ","
       << csvField(r.error.empty() ? r.status : "error: " + r.error);
    if (!r.error.empty())
    {
      os << "\n";
      continue;
    }
    os << "," << r.objects << "," << s.gt_segments << "," << s.pred_segments << "," << s.matches;
    std::snprintf(buf, sizeof(buf), ",%.4f,%.4f,%.4f", s.precision(), s.recall(), s.f1());
    os << buf << "," << s.over_segmented << "," << s.under_segmented << "," << s.table_points << ","
       << s.table_as_object;
    std::snprintf(buf, sizeof(buf), ",%.4f", s.tablePercent());
    os << buf;
    for (const auto& t : rep.timings)
    {
      double ms = r.total_ms;
      bool found = t.name == "total";
      for (const auto& st : r.timings)
        if (!found && st.name == t.name)
        {
          ms = st.ms;
          found = true;
        }
      if (found)
      {
        std::snprintf(buf, sizeof(buf), ",%.3f", ms);
        os << buf;
      }
      else
        os << ",";
    }
    os << "\n";
  }
  return os.str();
}

}  // namespace

int main(int argc, char** argv)
{
  tabletop::keepLargeBuffersMapped();
  std::string dir, csv;
  tabletop::PipelineOptions pipeline;
  std::size_t limit = 0;
  bool verbose = false;
  for (int i = 1; i < argc; ++i)
  {
    const std::string a = argv[i];
    auto value = [&](const char* name) -> std::string
    {
      if (i + 1 >= argc)
      {
        std::cerr << kTool << ": " << name << " needs a value" << std::endl;
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "-h" || a == "--help")
    {
      usage(std::cout);
      return 0;
    }
    else if (a == "--csv")
      csv = value("--csv");
    else if (a == "--limit")
    {
      const std::string v = value("--limit");
      char* end = nullptr;
      const long n = std::strtol(v.c_str(), &end, 10);
      if (v.empty() || *end != '\0' || n < 1)
      {
        std::cerr << kTool << ": --limit needs a positive integer, got '" << v << "'" << std::endl;
        return 2;
      }
      limit = static_cast<std::size_t>(n);
    }
    else if (a == "--verbose" || a == "-v")
      verbose = true;
    else if (a.size() > 1 && a[0] == '-')
    {
      bool taken = false;
      try
      {
        taken = pipeline.take(argc, argv, i);
      }
      catch (const std::exception& e)
      {
        std::cerr << kTool << ": " << e.what() << std::endl;
        return 2;
      }
      if (taken) continue;
      std::cerr << kTool << ": unknown option " << a << " (see --help)" << std::endl;
      return 2;
    }
    else if (dir.empty())
      dir = a;
    else
    {
      std::cerr << kTool << ": more than one dataset directory (" << dir << ", " << a << ")" << std::endl;
      return 2;
    }
  }
  if (dir.empty())
  {
    usage(std::cerr);
    return 2;
  }

  tabletop::StepList steps;
  try
  {
    steps = pipeline.build();
  }
  catch (const std::exception& e)
  {
    std::cerr << kTool << ": " << e.what() << std::endl;
    return 2;
  }
  std::printf("pipeline: %s\n", steps.describe().c_str());

  tabletop::EvalOptions options;
  options.limit = limit;
  tabletop::EvalReport rep;
  try
  {
    rep = tabletop::evaluateDataset(
        dir, steps, options,
        [&](const tabletop::SceneResult& r, std::size_t i, std::size_t n)
        {
          if (!r.error.empty())
          {
            std::fflush(stdout);
            std::cerr << kTool << ": " << r.name << ": " << r.error << std::endl;
            return;
          }
          std::printf("[%zu/%zu] %s (%s): %s, %zu objects, %.0f ms%s%s\n", i + 1, n, r.name.c_str(), r.category.c_str(),
                      tabletop::formatCounts(r.score).c_str(), r.objects, r.total_ms,
                      r.status == "ok" ? "" : ", status: ", r.status == "ok" ? "" : r.status.c_str());
          if (verbose)
            std::printf(
                "    missed gt %s, unmatched predicted %s, over-segmented gt %s, under-segmenting predicted %s\n",
                labelList(r.score.missed_gt).c_str(), labelList(r.score.unmatched_pred).c_str(),
                labelList(r.score.over_gt).c_str(), labelList(r.score.under_pred).c_str());
          if (verbose && r.object_score.gt_segments != r.score.gt_segments)
            std::printf("    an object's parts merged counting as that object: %s\n",
                        tabletop::formatCounts(r.object_score).c_str());
          std::fflush(stdout);
        });
  }
  catch (const tabletop::CloudIoError& e)
  {
    std::cerr << kTool << ": " << dir << ": " << e.what() << std::endl;
    return 2;
  }
  catch (const std::exception& e)  // InvalidParameter from the pipeline's constructor
  {
    std::cerr << kTool << ": " << e.what() << std::endl;
    return 2;
  }

  if (rep.scenes.empty())
  {
    std::cerr << kTool << ": " << dir << ": no labelled .pcd files (" << rep.skipped_unlabelled
              << " without a label field)" << std::endl;
    return 1;
  }
  const std::size_t ok = rep.scenes.size() - rep.failed;
  std::printf("overall (%zu scenes): %s\n", ok, tabletop::formatCounts(rep.totals).c_str());
  std::printf(
      "overall, an object's parts merged count as that object (labels 20-29 one object, 30-39 the next, "
      "...): %s\n",
      tabletop::formatCounts(rep.object_totals).c_str());
  std::printf("F1 by category:");
  for (const auto& c : rep.categories)
    std::printf(" %s %.3f (%zu scenes, P %.3f R %.3f)%s", c.category.c_str(), c.totals.f1(), c.totals.scenes,
                c.totals.precision(), c.totals.recall(), &c == &rep.categories.back() ? "" : ";");
  std::printf("\n");
  std::printf("timing (ms over %zu scenes, median / p95):\n", ok);
  for (const auto& t : rep.timings) std::printf("  %-14s %8.1f / %8.1f\n", t.name.c_str(), t.median_ms, t.p95_ms);
  std::printf("labels hash: %016llx (the predicted labels of every scene, in order)\n",
              static_cast<unsigned long long>(rep.labels_hash));
  if (rep.skipped_unlabelled) std::printf("skipped %zu .pcd files without a label field\n", rep.skipped_unlabelled);
  if (rep.failed) std::printf("%zu scenes could not be loaded\n", rep.failed);

  if (!csv.empty())
  {
    try
    {
      tabletop::writeTextAtomic(csv, csvReport(rep));
      std::printf("wrote %s\n", csv.c_str());
    }
    catch (const std::exception& e)
    {
      std::cerr << kTool << ": " << csv << ": " << e.what() << std::endl;
      return 2;
    }
  }
  return rep.failed ? 1 : 0;
}
