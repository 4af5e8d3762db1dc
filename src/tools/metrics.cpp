#include "tools/metrics.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <stdexcept>
#include <unordered_map>
#include <utility>

namespace tabletop
{

double safeRatio(std::size_t num, std::size_t den, std::size_t other)
{
  if (den == 0) return other == 0 ? 1.0 : 0.0;
  return static_cast<double>(num) / static_cast<double>(den);
}

double SegmentCounts::f1() const
{
  const double p = precision(), r = recall();
  return p + r > 0.0 ? 2.0 * p * r / (p + r) : 0.0;
}

double SegmentCounts::tablePercent() const
{
  return table_points == 0 ? 0.0 : 100.0 * static_cast<double>(table_as_object) / static_cast<double>(table_points);
}

SegmentCounts& SegmentCounts::operator+=(const SegmentCounts& o)
{
  gt_segments += o.gt_segments;
  pred_segments += o.pred_segments;
  matches += o.matches;
  over_segmented += o.over_segmented;
  under_segmented += o.under_segmented;
  table_points += o.table_points;
  table_as_object += o.table_as_object;
  return *this;
}

namespace
{

void checkOptions(const std::vector<uint32_t>& gt, const std::vector<uint32_t>& pred, const MetricOptions& opt)
{
  if (gt.size() != pred.size())
    throw std::invalid_argument("scoreScene: ground truth has " + std::to_string(gt.size()) +
                                " labels but the prediction has " + std::to_string(pred.size()));
  if (!(opt.match_iou > 0.0 && opt.match_iou <= 1.0))
    throw std::invalid_argument("scoreScene: match_iou must be in (0, 1]");
  if (!(opt.split_fraction > 0.0 && opt.split_fraction <= 1.0))
    throw std::invalid_argument("scoreScene: split_fraction must be in (0, 1]");
}

SceneScore scoreSegments(const std::vector<uint32_t>& gt, const std::vector<uint32_t>& pred, const MetricOptions& opt)
{
  SceneScore s;
  // Segment sizes and the gt x pred intersection table (only object gt labels and pred > 0).
  std::unordered_map<uint32_t, std::size_t> gt_size, pred_size;
  std::unordered_map<uint64_t, std::size_t> inter;
  for (std::size_t i = 0; i < gt.size(); ++i)
  {
    const uint32_t g = gt[i], p = pred[i];
    const bool g_obj = g >= opt.gt_object_min_label;
    if (g >= opt.gt_table_min_label && g <= opt.gt_table_max_label && !g_obj)
    {
      ++s.table_points;
      if (p > 0) ++s.table_as_object;
    }
    if (g_obj) ++gt_size[g];
    if (p > 0) ++pred_size[p];
    if (g_obj && p > 0) ++inter[(static_cast<uint64_t>(g) << 32) | p];
  }

  auto kept = [&](const std::unordered_map<uint32_t, std::size_t>& sizes)
  {
    std::map<uint32_t, std::size_t> out;  // sorted by label
    for (const auto& kv : sizes)
      if (kv.second >= opt.min_segment_points) out.insert(kv);
    return out;
  };
  const std::map<uint32_t, std::size_t> gts = kept(gt_size), preds = kept(pred_size);
  s.gt_segments = gts.size();
  s.pred_segments = preds.size();

  // Overlaps between kept segments, with their IoU.
  struct Overlap
  {
    uint32_t g, p;
    std::size_t n;
    double iou;
  };
  std::vector<Overlap> overlaps;
  for (const auto& kv : inter)
  {
    const uint32_t g = static_cast<uint32_t>(kv.first >> 32), p = static_cast<uint32_t>(kv.first & 0xffffffffu);
    const auto gi = gts.find(g), pi = preds.find(p);
    if (gi == gts.end() || pi == preds.end()) continue;
    const double uni = static_cast<double>(gi->second + pi->second - kv.second);
    overlaps.push_back({g, p, kv.second, static_cast<double>(kv.second) / uni});
  }
  // Deterministic order: IoU descending, then labels.
  std::sort(overlaps.begin(), overlaps.end(),
            [](const Overlap& a, const Overlap& b)
            {
              if (a.iou != b.iou) return a.iou > b.iou;
              return a.g != b.g ? a.g < b.g : a.p < b.p;
            });

  // One-to-one matching, greedy by IoU.
  std::map<uint32_t, bool> gt_matched, pred_matched;
  for (const auto& o : overlaps)
  {
    if (o.iou < opt.match_iou) break;
    if (gt_matched[o.g] || pred_matched[o.p]) continue;
    gt_matched[o.g] = pred_matched[o.p] = true;
    s.matched.push_back({o.g, o.p, o.iou});
  }
  s.matches = s.matched.size();
  std::sort(s.matched.begin(), s.matched.end(),
            [](const SegmentMatch& a, const SegmentMatch& b) { return a.gt_label < b.gt_label; });
  for (const auto& kv : gts)
    if (!gt_matched[kv.first]) s.missed_gt.push_back(kv.first);
  for (const auto& kv : preds)
    if (!pred_matched[kv.first]) s.unmatched_pred.push_back(kv.first);

  // Over / under segmentation: pieces holding >= split_fraction of a gt segment.
  std::map<uint32_t, int> pieces_of_gt, gts_of_pred;
  for (const auto& o : overlaps)
  {
    if (static_cast<double>(o.n) >= opt.split_fraction * static_cast<double>(gts.at(o.g)))
    {
      ++pieces_of_gt[o.g];
      ++gts_of_pred[o.p];
    }
  }
  for (const auto& kv : pieces_of_gt)
    if (kv.second >= 2) s.over_gt.push_back(kv.first);
  for (const auto& kv : gts_of_pred)
    if (kv.second >= 2) s.under_pred.push_back(kv.first);
  s.over_segmented = s.over_gt.size();
  s.under_segmented = s.under_pred.size();
  return s;
}

}  // namespace

std::vector<uint32_t> mergeMatchedParts(const std::vector<uint32_t>& gt, const std::vector<uint32_t>& pred,
                                        const MetricOptions& opt)
{
  checkOptions(gt, pred, opt);
  if (opt.part_group == 0) return gt;
  std::map<uint32_t, std::size_t> gt_size, pred_size;
  std::map<std::pair<uint32_t, uint32_t>, std::size_t> inter;
  for (std::size_t i = 0; i < gt.size(); ++i)
  {
    const uint32_t g = gt[i], p = pred[i];
    if (g >= opt.gt_object_min_label) ++gt_size[g];
    if (p > 0) ++pred_size[p];
    if (g >= opt.gt_object_min_label && p > 0) ++inter[{g, p}];
  }
  // Merging candidates: a predicted segment and the parts of one object of which it holds
  // split_fraction or more, when those are two or more, with the IoU of it and their union.
  struct Merge
  {
    uint32_t p;
    std::vector<uint32_t> parts;  // ascending
    double iou;
  };
  std::map<std::pair<uint32_t, uint32_t>, Merge> by_object;                           // (object, pred)
  std::map<std::pair<uint32_t, uint32_t>, std::pair<std::size_t, std::size_t>> sums;  // held points, union size
  for (const auto& [gp, n] : inter)
  {
    const auto& [g, p] = gp;
    if (gt_size[g] < opt.min_segment_points || pred_size[p] < opt.min_segment_points) continue;
    if (double(n) < opt.split_fraction * double(gt_size[g])) continue;
    const std::pair<uint32_t, uint32_t> key{g / opt.part_group, p};
    by_object[key].p = p;
    by_object[key].parts.push_back(g);  // inter is ordered by (g, p): ascending per key
    sums[key].first += n;
    sums[key].second += gt_size[g];
  }
  std::vector<Merge> merges;
  for (auto& [key, m] : by_object)
  {
    if (m.parts.size() < 2) continue;
    const auto [held, uni] = sums[key];
    m.iou = double(held) / double(uni + pred_size[m.p] - held);
    if (m.iou >= opt.match_iou) merges.push_back(m);
  }
  std::sort(merges.begin(), merges.end(),
            [](const Merge& a, const Merge& b)
            {
              if (a.iou != b.iou) return a.iou > b.iou;
              return a.parts.front() != b.parts.front() ? a.parts.front() < b.parts.front() : a.p < b.p;
            });
  std::map<uint32_t, uint32_t> relabel;  // part -> the lowest part of its accepted merge
  std::map<uint32_t, bool> pred_taken;
  for (const Merge& m : merges)
  {
    bool free = !pred_taken[m.p];
    for (uint32_t g : m.parts) free = free && !relabel.count(g);
    if (!free) continue;
    pred_taken[m.p] = true;
    for (uint32_t g : m.parts) relabel[g] = m.parts.front();
  }
  std::vector<uint32_t> out = gt;
  for (uint32_t& g : out)
  {
    const auto r = relabel.find(g);
    if (r != relabel.end()) g = r->second;
  }
  return out;
}

SceneScore scoreScene(const std::vector<uint32_t>& gt, const std::vector<uint32_t>& pred, const MetricOptions& opt)
{
  checkOptions(gt, pred, opt);
  if (opt.part_group == 0) return scoreSegments(gt, pred, opt);
  return scoreSegments(mergeMatchedParts(gt, pred, opt), pred, opt);
}

std::string formatCounts(const SegmentCounts& c)
{
  char buf[256];
  std::snprintf(buf, sizeof(buf),
                "P %.3f R %.3f F1 %.3f (matches %zu, predicted %zu, gt %zu) over %zu under %zu "
                "table-as-object %.2f %%",
                c.precision(), c.recall(), c.f1(), c.matches, c.pred_segments, c.gt_segments, c.over_segmented,
                c.under_segmented, c.tablePercent());
  return buf;
}

}  // namespace tabletop
