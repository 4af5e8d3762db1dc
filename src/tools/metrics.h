/**
 * \file metrics.h
 * \brief Object segmentation accuracy: pure functions over per-point label vectors.
 *
 * Points are identified by their index; gt[i] and pred[i] label the same point.
 *
 * - Ground-truth object segments: every distinct label >= MetricOptions::gt_object_min_label
 *   (mOSD: 20; disjoint parts of one object have labels of their own), at least
 *   MetricOptions::min_segment_points points.
 * - Predicted segments: every distinct label > 0 with at least min_segment_points points.
 * - Segments under min_segment_points are ignored everywhere (not counted, not matched, not
 *   taken into account for over-/under-segmentation).
 * - A ground-truth and a predicted segment match when their IoU (in points) is >= match_iou.
 *   Matching is one-to-one (greedy by decreasing IoU; with match_iou > 0.5 it is unique by
 *   construction, at exactly 0.5 two halves may tie and only one of them matches).
 * - Precision P = matches / predicted, recall R = matches / ground truth, F1 = 2PR / (P + R).
 *   A zero denominator gives 1 when the other count is zero too (nothing to find, nothing found)
 *   and 0 otherwise: an empty prediction of a scene that has objects has P = R = F1 = 0.
 * - Over-segmented: a ground-truth segment of which 2+ predicted segments each hold
 *   >= split_fraction of the ground-truth segment's points.
 * - Under-segmented: a predicted segment that holds >= split_fraction of the points of each of
 *   2+ ground-truth segments.
 * - Table points: gt label in [gt_table_min_label, gt_table_max_label] (mOSD: 1..9); those with
 *   pred > 0 (any predicted label, small segments included) are "table labelled as object".
 *
 * - Parts of one object (MetricOptions::part_group > 0; mOSD: 10): gt labels g and h with
 *   g / part_group == h / part_group are disjoint parts of one object (mOSD labels 20-29 the first
 *   object, 30-39 the second, ...). A predicted segment that merges parts of one object (holds
 *   >= split_fraction of two or more of them) and matches the union of the parts it merges
 *   (IoU >= match_iou) is scored against that union, which counts as one gt segment: merging the
 *   parts of one object is not an under-segmentation. Merges are taken greedily by IoU (a part in
 *   one merge only); the relabelled ground truth is then scored as above. A predicted segment that
 *   holds one part is scored against that part, so keeping parts apart scores as without part_group.
 *   With part_group 0 every gt label is its own segment (the strict, segment-level score).
 *
 * Totals accumulate scenes micro-averaged: counts are summed, then P, R, F1 are computed.
 */
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace tabletop
{

/// \brief What counts as a segment, a match and a split; the defaults are mOSD's conventions.
struct MetricOptions
{
  uint32_t gt_object_min_label = 20;  ///< ground-truth labels >= this are object segments
  uint32_t gt_table_min_label = 1;    ///< ground-truth table labels: [min, max]
  uint32_t gt_table_max_label = 9;
  std::size_t min_segment_points = 100;  ///< smaller segments (gt and predicted) are ignored, points
  double match_iou = 0.5;                ///< IoU (0..1) from which a gt and a predicted segment match
  double split_fraction = 0.2;           ///< fraction (0..1) of a gt segment that counts for over/under-segmentation
  uint32_t part_group = 0;  ///< > 0: gt labels equal after division by this are parts of one object (mOSD: 10)
};

/// \brief The ground truth with the parts that one predicted segment merges (see metrics.h,
/// part_group) relabelled to the lowest of them; `gt` itself when part_group is 0.
std::vector<uint32_t> mergeMatchedParts(const std::vector<uint32_t>& gt, const std::vector<uint32_t>& pred,
                                        const MetricOptions& options);

/// \brief Ratio with the convention of metrics.h: 0/0 = 1 when `other` is 0 too, else 0.
double safeRatio(std::size_t num, std::size_t den, std::size_t other);

/// \brief Counts of one scene (or, summed, of many) and the scores derived from them.
struct SegmentCounts
{
  std::size_t gt_segments = 0;      ///< ground-truth object segments considered
  std::size_t pred_segments = 0;    ///< predicted segments considered
  std::size_t matches = 0;          ///< one-to-one matches with IoU >= match_iou
  std::size_t over_segmented = 0;   ///< gt segments split into 2+ large predicted pieces
  std::size_t under_segmented = 0;  ///< predicted segments holding large parts of 2+ gt segments
  std::size_t table_points = 0;     ///< points with a ground-truth table label
  std::size_t table_as_object = 0;  ///< of those, points with a predicted label > 0

  /// \brief matches / pred_segments (see metrics.h for zero denominators), 0..1.
  double precision() const { return safeRatio(matches, pred_segments, gt_segments); }
  /// \brief matches / gt_segments (see metrics.h for zero denominators), 0..1.
  double recall() const { return safeRatio(matches, gt_segments, pred_segments); }
  /// \brief 2PR / (P + R), 0 when P + R = 0.
  double f1() const;
  /// \brief table_as_object / table_points in percent (0 when there are no table points).
  double tablePercent() const;

  SegmentCounts& operator+=(const SegmentCounts& o);
};

/// \brief One matched pair.
struct SegmentMatch
{
  uint32_t gt_label = 0;
  uint32_t pred_label = 0;
  double iou = 0.0;
};

/// \brief Score of one scene: the counts, plus which segments were matched, missed or split (for diagnostics).
struct SceneScore : SegmentCounts
{
  std::vector<SegmentMatch> matched;     ///< sorted by gt label
  std::vector<uint32_t> missed_gt;       ///< gt segments without a match, sorted
  std::vector<uint32_t> unmatched_pred;  ///< predicted segments without a match, sorted
  std::vector<uint32_t> over_gt;         ///< the over-segmented gt labels, sorted
  std::vector<uint32_t> under_pred;      ///< the under-segmenting predicted labels, sorted
};

/// \brief Scores one scene. Throws std::invalid_argument when gt and pred differ in size or
/// the options are out of range (match_iou, split_fraction not in (0, 1]).
SceneScore scoreScene(const std::vector<uint32_t>& gt, const std::vector<uint32_t>& pred,
                      const MetricOptions& options = MetricOptions());

/// \brief Micro-averaged accumulation over scenes: counts are summed, scores come from the sums.
struct Totals : SegmentCounts
{
  std::size_t scenes = 0;

  /// \brief Adds one scene's counts.
  void add(const SegmentCounts& scene)
  {
    *this += scene;
    ++scenes;
  }
};

/// \brief One line: "P 0.950 R 0.930 F1 0.940 (matches 93, predicted 98, gt 100) over 2 under 3 table-as-object 0.41
/// %".
std::string formatCounts(const SegmentCounts& c);

}  // namespace tabletop
