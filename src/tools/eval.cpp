#include "tools/eval.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <map>
#include <system_error>

#include "tools/cloud_io.h"

namespace tabletop
{

std::string mosdCategory(const std::string& file_name)
{
  const std::string prefix = "learn", suffix = ".pcd";
  if (file_name.compare(0, 7, "clutter") == 0) return "clutter";  // tabletop_make_scene --clutter scenes
  // learn<N>.pcd, N decimal without sign
  if (file_name.size() <= prefix.size() + suffix.size() || file_name.compare(0, prefix.size(), prefix) != 0 ||
      file_name.compare(file_name.size() - suffix.size(), suffix.size(), suffix) != 0)
    return "other";
  const std::string digits = file_name.substr(prefix.size(), file_name.size() - prefix.size() - suffix.size());
  if (digits.empty() || digits.size() > 6 ||
      !std::all_of(digits.begin(), digits.end(), [](unsigned char c) { return std::isdigit(c) != 0; }))
    return "other";
  const int n = std::stoi(digits);
  if (n <= 16) return "boxes";
  if (n <= 24) return "stacked boxes";
  if (n <= 32) return "occluded";
  if (n <= 44) return "cylinders";
  return "other";
}

bool naturalLess(const std::string& a, const std::string& b)
{
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size())
  {
    const bool da = std::isdigit(static_cast<unsigned char>(a[i])) != 0;
    const bool db = std::isdigit(static_cast<unsigned char>(b[j])) != 0;
    if (da && db)
    {
      std::size_t ie = i, je = j;
      while (ie < a.size() && std::isdigit(static_cast<unsigned char>(a[ie]))) ++ie;
      while (je < b.size() && std::isdigit(static_cast<unsigned char>(b[je]))) ++je;
      // compare values: strip leading zeros, then by length, then lexically
      std::size_t is = i, js = j;
      while (is + 1 < ie && a[is] == '0') ++is;
      while (js + 1 < je && b[js] == '0') ++js;
      if (ie - is != je - js) return ie - is < je - js;
      const int c = a.compare(is, ie - is, b, js, je - js);
      if (c != 0) return c < 0;
      if (ie - i != je - j)  // same value, fewer leading zeros first
        return ie - i < je - j;
      i = ie;
      j = je;
    }
    else
    {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  return a.size() - i < b.size() - j;
}

std::vector<std::string> listLabelledPcds(const std::string& dir, std::size_t* unlabelled)
{
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw CloudIoError(ec ? ec.message() : std::string(fs::exists(dir, ec) ? "not a directory" : "no such directory"));
  std::vector<std::string> names;
  fs::directory_iterator it(dir, ec);
  if (ec) throw CloudIoError("cannot list: " + ec.message());
  for (; it != fs::directory_iterator(); it.increment(ec))
  {
    if (ec) throw CloudIoError("cannot list: " + ec.message());
    const fs::path p = it->path();
    std::string ext = p.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (ext == ".pcd" && it->is_regular_file(ec)) names.push_back(p.filename().string());
  }
  std::sort(names.begin(), names.end(), naturalLess);
  std::vector<std::string> out;
  std::size_t skipped = 0;
  for (const auto& n : names)
  {
    const std::string path = (fs::path(dir) / n).string();
    bool labelled = false;
    try
    {
      const auto fields = pcdFieldNames(path);
      labelled = std::find(fields.begin(), fields.end(), "label") != fields.end();
    }
    catch (const CloudIoError&)
    {
      labelled = true;  // keep it: evaluateDataset reports why it cannot be read
    }
    if (labelled)
      out.push_back(path);
    else
      ++skipped;
  }
  if (unlabelled) *unlabelled = skipped;
  return out;
}

uint64_t labelsHash(const std::vector<uint32_t>& labels, uint64_t h)
{
  for (uint32_t l : labels)
    for (int b = 0; b < 4; ++b)
    {
      h ^= (l >> (8 * b)) & 0xffu;
      h *= 1099511628211ull;
    }
  return h;
}

TimingSummary summarizeTimes(const std::string& name, std::vector<double> v)
{
  TimingSummary s;
  s.name = name;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  s.median_ms = n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  const std::size_t rank = static_cast<std::size_t>(std::ceil(0.95 * static_cast<double>(n)));
  s.p95_ms = v[std::min(n, std::max<std::size_t>(rank, 1)) - 1];
  return s;
}

EvalReport evaluateDataset(const std::string& dir, const PipelineParams& params, const EvalOptions& options,
                           const std::function<void(const SceneResult&, std::size_t, std::size_t)>& on_scene)
{
  return evaluateDataset(dir, StepList::defaults(params), options, on_scene);  // validates
}

EvalReport evaluateDataset(const std::string& dir, const StepList& steps, const EvalOptions& options,
                           const std::function<void(const SceneResult&, std::size_t, std::size_t)>& on_scene)
{
  const TabletopPipeline pipeline(steps);  // checks
  EvalReport report;
  report.labels_hash = labelsHash({});
  std::vector<std::string> files = listLabelledPcds(dir, &report.skipped_unlabelled);
  if (options.limit > 0 && files.size() > options.limit) files.resize(options.limit);

  std::vector<std::string> stage_order;
  std::map<std::string, std::vector<double>> stage_times;
  std::vector<double> totals;
  std::map<std::string, Totals> by_category;

  for (std::size_t i = 0; i < files.size(); ++i)
  {
    SceneResult r;
    r.name = std::filesystem::path(files[i]).filename().string();
    r.category = mosdCategory(r.name);
    try
    {
      const LoadedCloud cloud = loadCloud(files[i]);
      if (!cloud.has_labels) throw CloudIoError("no label field");
      withTypedCloud(cloud,
                     [&](const auto& typed)
                     {
                       using PointT = typename std::decay_t<decltype(typed)>::PointType;
                       PipelineResult<PointT> result;
                       pipeline.process(typed, result);
                       r.status = result.status;
                       r.objects = result.objects.size();
                       r.timings = result.timings;
                       r.total_ms = result.total_ms;
                       MetricOptions strict = options.metric, parts = options.metric;
                       strict.part_group = 0;
                       parts.part_group = options.part_group;
                       r.score = scoreScene(cloud.labels, result.labels, strict);
                       r.object_score = scoreScene(cloud.labels, result.labels, parts);
                       r.labels_hash = labelsHash(result.labels);
                     });
    }
    catch (const std::exception& e)  // CloudIoError, or a size mismatch from scoreScene
    {
      r.error = e.what();
    }

    if (r.error.empty())
    {
      report.totals.add(r.score);
      report.object_totals.add(r.object_score);
      by_category[r.category].add(r.score);
      for (const auto& t : r.timings)
      {
        if (!stage_times.count(t.name)) stage_order.push_back(t.name);
        stage_times[t.name].push_back(t.ms);
      }
      totals.push_back(r.total_ms);
      report.labels_hash = labelsHash(
          {static_cast<uint32_t>(r.labels_hash), static_cast<uint32_t>(r.labels_hash >> 32)}, report.labels_hash);
    }
    else
    {
      ++report.failed;
    }
    report.scenes.push_back(r);
    if (on_scene) on_scene(report.scenes.back(), i, files.size());
  }

  for (const char* c : {"boxes", "stacked boxes", "occluded", "cylinders", "clutter", "other"})
    if (by_category.count(c)) report.categories.push_back({c, by_category[c]});
  for (const auto& name : stage_order) report.timings.push_back(summarizeTimes(name, stage_times[name]));
  report.timings.push_back(summarizeTimes("total", totals));
  return report;
}

}  // namespace tabletop
