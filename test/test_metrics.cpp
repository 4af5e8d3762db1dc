// Unit tests of the segmentation accuracy metric on hand-made label sets.
#include <gtest/gtest.h>

#include <cstdint>
#include <stdexcept>
#include <vector>

#include "tools/metrics.h"

namespace
{

using Labels = std::vector<uint32_t>;

/// Sets labels[begin, begin + n) to value.
void fill(Labels& labels, std::size_t begin, std::size_t n, uint32_t value)
{
  for (std::size_t i = begin; i < begin + n; ++i) labels.at(i) = value;
}

/// A scene of 2000 points: 0..999 table (label 1..3), 1000..1199 object 20, 1200..1499 object 21,
/// 1500..1999 invalid / background (0).
Labels groundTruth()
{
  Labels gt(2000, 0);
  fill(gt, 0, 400, 1);
  fill(gt, 400, 300, 2);
  fill(gt, 700, 300, 3);
  fill(gt, 1000, 200, 20);
  fill(gt, 1200, 300, 21);
  return gt;
}

TEST(Metrics, PerfectPrediction)
{
  const Labels gt = groundTruth();
  Labels pred(gt.size(), 0);
  fill(pred, 1000, 200, 7);  // predicted label values need not equal gt values
  fill(pred, 1200, 300, 2);
  const tabletop::SceneScore s = tabletop::scoreScene(gt, pred);
  EXPECT_EQ(s.gt_segments, 2u);
  EXPECT_EQ(s.pred_segments, 2u);
  EXPECT_EQ(s.matches, 2u);
  EXPECT_DOUBLE_EQ(s.precision(), 1.0);
  EXPECT_DOUBLE_EQ(s.recall(), 1.0);
  EXPECT_DOUBLE_EQ(s.f1(), 1.0);
  EXPECT_EQ(s.over_segmented, 0u);
  EXPECT_EQ(s.under_segmented, 0u);
  EXPECT_EQ(s.table_points, 1000u);
  EXPECT_EQ(s.table_as_object, 0u);
  EXPECT_DOUBLE_EQ(s.tablePercent(), 0.0);
  ASSERT_EQ(s.matched.size(), 2u);
  EXPECT_EQ(s.matched[0].gt_label, 20u);
  EXPECT_EQ(s.matched[0].pred_label, 7u);
  EXPECT_DOUBLE_EQ(s.matched[0].iou, 1.0);
  EXPECT_TRUE(s.missed_gt.empty());
  EXPECT_TRUE(s.unmatched_pred.empty());
}

TEST(Metrics, MergedPairIsUnderSegmented)
{
  const Labels gt = groundTruth();
  Labels pred(gt.size(), 0);
  fill(pred, 1000, 500, 1);  // objects 20 and 21 as one segment
  const tabletop::SceneScore s = tabletop::scoreScene(gt, pred);
  EXPECT_EQ(s.gt_segments, 2u);
  EXPECT_EQ(s.pred_segments, 1u);
  // IoU with 21 is 300 / 500 = 0.6: still a match; with 20 it is 0.4.
  EXPECT_EQ(s.matches, 1u);
  ASSERT_EQ(s.matched.size(), 1u);
  EXPECT_EQ(s.matched[0].gt_label, 21u);
  EXPECT_NEAR(s.matched[0].iou, 0.6, 1e-12);
  EXPECT_EQ(s.missed_gt, Labels({20}));
  EXPECT_DOUBLE_EQ(s.precision(), 1.0);
  EXPECT_DOUBLE_EQ(s.recall(), 0.5);
  EXPECT_NEAR(s.f1(), 2.0 / 3.0, 1e-12);
  EXPECT_EQ(s.under_segmented, 1u);
  EXPECT_EQ(s.under_pred, Labels({1}));
  EXPECT_EQ(s.over_segmented, 0u);
}

TEST(Metrics, SplitObjectIsOverSegmented)
{
  const Labels gt = groundTruth();
  Labels pred(gt.size(), 0);
  fill(pred, 1000, 130, 1);  // object 20 (200 points) split 130 / 70
  fill(pred, 1130, 70, 2);
  fill(pred, 1200, 300, 3);  // object 21 right
  // The 70-point piece is below 100 points and so ignored; object 22 is split into two large pieces.
  Labels gt2 = gt;
  Labels pred2 = pred;
  gt2.resize(2400, 0);
  pred2.resize(2400, 0);
  fill(gt2, 2000, 400, 22);   // object 22: 400 points
  fill(pred2, 2000, 250, 4);  // 62.5 % -> IoU 0.625, matches
  fill(pred2, 2250, 150, 5);  // 37.5 % -> IoU 0.375, over-segmentation piece
  const tabletop::SceneScore s = tabletop::scoreScene(gt2, pred2);
  EXPECT_EQ(s.gt_segments, 3u);
  EXPECT_EQ(s.pred_segments, 4u);  // labels 1, 3, 4, 5 (label 2 has 70 points)
  EXPECT_EQ(s.matches, 3u);        // 20-1 (IoU 0.65), 21-3, 22-4
  EXPECT_DOUBLE_EQ(s.precision(), 0.75);
  EXPECT_DOUBLE_EQ(s.recall(), 1.0);
  EXPECT_NEAR(s.f1(), 2 * 0.75 / 1.75, 1e-12);
  // Object 20's second piece is ignored (70 < 100 points), so only object 22 is over-segmented.
  EXPECT_EQ(s.over_segmented, 1u);
  EXPECT_EQ(s.over_gt, Labels({22}));
  EXPECT_EQ(s.under_segmented, 0u);
  EXPECT_EQ(s.unmatched_pred, Labels({5}));
}

TEST(Metrics, SplitIntoEqualHalvesMatchesOnlyOnce)
{
  Labels gt(400, 20);
  Labels pred(400, 1);
  fill(pred, 200, 200, 2);  // two halves, IoU exactly 0.5 each
  const tabletop::SceneScore s = tabletop::scoreScene(gt, pred);
  EXPECT_EQ(s.matches, 1u);  // one-to-one
  EXPECT_EQ(s.pred_segments, 2u);
  EXPECT_EQ(s.over_segmented, 1u);
  EXPECT_DOUBLE_EQ(s.precision(), 0.5);
  EXPECT_DOUBLE_EQ(s.recall(), 1.0);
}

TEST(Metrics, SmallSegmentsAreIgnored)
{
  Labels gt = groundTruth();
  gt.resize(2300, 0);
  fill(gt, 2000, 99, 30);   // 99 points: ignored ground truth
  fill(gt, 2099, 100, 31);  // exactly 100: counted
  Labels pred(gt.size(), 0);
  fill(pred, 1000, 200, 1);
  fill(pred, 1200, 300, 2);
  fill(pred, 2000, 99, 3);   // 99 points on the ignored gt segment: ignored too
  fill(pred, 2099, 100, 4);  // matches 31
  fill(pred, 2200, 50, 5);   // a 50-point false positive: ignored
  const tabletop::SceneScore s = tabletop::scoreScene(gt, pred);
  EXPECT_EQ(s.gt_segments, 3u);
  EXPECT_EQ(s.pred_segments, 3u);
  EXPECT_EQ(s.matches, 3u);
  EXPECT_DOUBLE_EQ(s.f1(), 1.0);
}

TEST(Metrics, IoUCountsBackgroundInTheUnion)
{
  const Labels gt = groundTruth();
  Labels pred(gt.size(), 0);
  fill(pred, 1000, 200, 1);  // object 20 ...
  fill(pred, 1500, 250, 1);  // ... plus 250 background points: IoU 200 / 450 < 0.5
  fill(pred, 1200, 300, 2);
  const tabletop::SceneScore s = tabletop::scoreScene(gt, pred);
  EXPECT_EQ(s.matches, 1u);
  EXPECT_EQ(s.missed_gt, Labels({20}));
  EXPECT_EQ(s.unmatched_pred, Labels({1}));
  EXPECT_DOUBLE_EQ(s.precision(), 0.5);
  EXPECT_DOUBLE_EQ(s.recall(), 0.5);
}

TEST(Metrics, EmptyPrediction)
{
  const Labels gt = groundTruth();
  const Labels pred(gt.size(), 0);
  const tabletop::SceneScore s = tabletop::scoreScene(gt, pred);
  EXPECT_EQ(s.gt_segments, 2u);
  EXPECT_EQ(s.pred_segments, 0u);
  EXPECT_EQ(s.matches, 0u);
  EXPECT_DOUBLE_EQ(s.precision(), 0.0);  // documented: 0 predictions of a scene with objects -> P = 0
  EXPECT_DOUBLE_EQ(s.recall(), 0.0);
  EXPECT_DOUBLE_EQ(s.f1(), 0.0);
  EXPECT_EQ(s.missed_gt, Labels({20, 21}));
}

TEST(Metrics, NothingToFindAndNothingFoundIsPerfect)
{
  Labels gt(500, 1);
  const Labels pred(500, 0);
  const tabletop::SceneScore s = tabletop::scoreScene(gt, pred);
  EXPECT_EQ(s.gt_segments, 0u);
  EXPECT_DOUBLE_EQ(s.precision(), 1.0);
  EXPECT_DOUBLE_EQ(s.recall(), 1.0);
  EXPECT_DOUBLE_EQ(s.f1(), 1.0);

  // False positives on an object-free scene: P = 0, R = 0 (nothing found that exists).
  Labels pred2(500, 0);
  fill(pred2, 0, 200, 1);
  const tabletop::SceneScore s2 = tabletop::scoreScene(gt, pred2);
  EXPECT_DOUBLE_EQ(s2.precision(), 0.0);
  EXPECT_DOUBLE_EQ(s2.recall(), 0.0);
  EXPECT_DOUBLE_EQ(s2.f1(), 0.0);
  EXPECT_DOUBLE_EQ(s2.tablePercent(), 40.0);
}

TEST(Metrics, TablePointsLabelledAsObject)
{
  const Labels gt = groundTruth();
  Labels pred(gt.size(), 0);
  fill(pred, 995, 205, 1);  // object 20 plus 5 table points (label 3)
  fill(pred, 1200, 300, 2);
  fill(pred, 0, 5, 9);      // a 5-point speck on the table: ignored as a segment, counted as table-as-object
  fill(pred, 1500, 40, 2);  // background points labelled: not table
  const tabletop::SceneScore s = tabletop::scoreScene(gt, pred);
  EXPECT_EQ(s.table_points, 1000u);
  EXPECT_EQ(s.table_as_object, 10u);
  EXPECT_DOUBLE_EQ(s.tablePercent(), 1.0);
  EXPECT_EQ(s.matches, 2u);
}

TEST(Metrics, MismatchedSizesThrow)
{
  const Labels gt(10, 20);
  const Labels pred(11, 1);
  EXPECT_THROW(tabletop::scoreScene(gt, pred), std::invalid_argument);
  tabletop::MetricOptions bad;
  bad.match_iou = 0.0;
  EXPECT_THROW(tabletop::scoreScene(gt, gt, bad), std::invalid_argument);
  bad = tabletop::MetricOptions();
  bad.split_fraction = 1.5;
  EXPECT_THROW(tabletop::scoreScene(gt, gt, bad), std::invalid_argument);
}

TEST(Metrics, EmptyScene)
{
  const tabletop::SceneScore s = tabletop::scoreScene({}, {});
  EXPECT_EQ(s.gt_segments, 0u);
  EXPECT_EQ(s.pred_segments, 0u);
  EXPECT_DOUBLE_EQ(s.f1(), 1.0);
  EXPECT_DOUBLE_EQ(s.tablePercent(), 0.0);
}

TEST(Metrics, TotalsAreMicroAveraged)
{
  // Scene A: one object, found. Scene B: one object missed, three false positives.
  Labels gt_a(300, 0);
  fill(gt_a, 0, 200, 20);
  Labels pred_a(300, 0);
  fill(pred_a, 0, 200, 1);
  Labels gt_b(1000, 1);
  fill(gt_b, 0, 200, 20);
  Labels pred_b(1000, 0);
  fill(pred_b, 300, 100, 1);
  fill(pred_b, 400, 100, 2);
  fill(pred_b, 500, 100, 3);

  tabletop::Totals t;
  t.add(tabletop::scoreScene(gt_a, pred_a));
  t.add(tabletop::scoreScene(gt_b, pred_b));
  EXPECT_EQ(t.scenes, 2u);
  EXPECT_EQ(t.matches, 1u);
  EXPECT_EQ(t.pred_segments, 4u);
  EXPECT_EQ(t.gt_segments, 2u);
  EXPECT_DOUBLE_EQ(t.precision(), 0.25);  // macro average would be 0.5
  EXPECT_DOUBLE_EQ(t.recall(), 0.5);
  EXPECT_NEAR(t.f1(), 1.0 / 3.0, 1e-12);
  EXPECT_EQ(t.table_points, 800u);
  EXPECT_EQ(t.table_as_object, 300u);
  EXPECT_DOUBLE_EQ(t.tablePercent(), 37.5);
}

TEST(Metrics, OptionsChangeWhatCounts)
{
  Labels gt(300, 0);
  fill(gt, 0, 50, 20);
  Labels pred(300, 0);
  fill(pred, 0, 50, 1);
  EXPECT_EQ(tabletop::scoreScene(gt, pred).gt_segments, 0u);
  tabletop::MetricOptions o;
  o.min_segment_points = 10;
  const tabletop::SceneScore s = tabletop::scoreScene(gt, pred, o);
  EXPECT_EQ(s.gt_segments, 1u);
  EXPECT_EQ(s.matches, 1u);
}

// Parts of one object (MetricOptions::part_group, mOSD's labels 20-29 one object, 30-39 the next).
// A scene of 3000 points: object 2 in three parts, 20 (1000..1199), 21 (1200..1499) and 22
// (1500..1699); object 3 one part, 30 (2000..2399); the rest background.
Labels partsGroundTruth()
{
  Labels gt(3000, 0);
  fill(gt, 1000, 200, 20);
  fill(gt, 1200, 300, 21);
  fill(gt, 1500, 200, 22);
  fill(gt, 2000, 400, 30);
  return gt;
}

tabletop::MetricOptions mosdParts()
{
  tabletop::MetricOptions o;
  o.part_group = 10;
  return o;
}

TEST(MetricsParts, MergingThePartsOfOneObjectIsOneMatch)
{
  const Labels gt = partsGroundTruth();
  Labels pred(gt.size(), 0);
  fill(pred, 1000, 700, 1);  // all three parts of object 2
  fill(pred, 2000, 400, 2);
  const tabletop::SceneScore strict = tabletop::scoreScene(gt, pred);
  EXPECT_EQ(strict.gt_segments, 4u);
  EXPECT_EQ(strict.matches, 1u);  // 30 only: the merge has IoU 0.43 with 21, under 0.5
  EXPECT_EQ(strict.under_segmented, 1u);
  const tabletop::SceneScore s = tabletop::scoreScene(gt, pred, mosdParts());
  EXPECT_EQ(s.gt_segments, 2u);
  EXPECT_EQ(s.matches, 2u);
  EXPECT_EQ(s.under_segmented, 0u);
  EXPECT_DOUBLE_EQ(s.f1(), 1.0);
}

TEST(MetricsParts, PartsKeptApartScoreAsWithoutGrouping)
{
  const Labels gt = partsGroundTruth();
  Labels pred(gt.size(), 0);
  fill(pred, 1000, 200, 1);
  fill(pred, 1200, 300, 2);
  fill(pred, 1500, 200, 3);
  fill(pred, 2000, 400, 4);
  const tabletop::SceneScore strict = tabletop::scoreScene(gt, pred), s = tabletop::scoreScene(gt, pred, mosdParts());
  EXPECT_EQ(s.gt_segments, 4u);
  EXPECT_EQ(s.matches, 4u);
  EXPECT_EQ(s.gt_segments, strict.gt_segments);
  EXPECT_EQ(s.matches, strict.matches);
}

TEST(MetricsParts, MergingTwoObjectsStaysUnderSegmented)
{
  const Labels gt = partsGroundTruth();
  Labels pred(gt.size(), 0);
  fill(pred, 1000, 500, 1);  // 20 + 21 (object 2)
  fill(pred, 1500, 200, 2);  // 22 (object 2) ...
  fill(pred, 2000, 400, 2);  // ... with 30 (object 3)
  const tabletop::SceneScore s = tabletop::scoreScene(gt, pred, mosdParts());
  EXPECT_EQ(s.gt_segments, 3u);  // 20+21 one, 22, 30
  EXPECT_EQ(s.matches, 2u);      // 20+21, and 30 (IoU 400 / 600)
  EXPECT_EQ(s.under_segmented, 1u);
  ASSERT_EQ(s.under_pred.size(), 1u);
  EXPECT_EQ(s.under_pred[0], 2u);
}

TEST(MetricsParts, ASubsetOfPartsMergedIsOneSegmentTheRestStayParts)
{
  const Labels gt = partsGroundTruth();
  Labels pred(gt.size(), 0);
  fill(pred, 1000, 500, 1);  // 20 + 21
  fill(pred, 1500, 200, 2);  // 22 alone
  fill(pred, 2000, 400, 3);
  const tabletop::SceneScore s = tabletop::scoreScene(gt, pred, mosdParts());
  EXPECT_EQ(s.gt_segments, 3u);
  EXPECT_EQ(s.matches, 3u);
  EXPECT_EQ(s.under_segmented, 0u);
  EXPECT_TRUE(s.unmatched_pred.empty());
}

TEST(MetricsParts, AMergeThatDoesNotMatchTheUnionChangesNothing)
{
  const Labels gt = partsGroundTruth();
  Labels pred(gt.size(), 0);
  fill(pred, 0, 1500, 1);  // 20 + 21 and 1000 background points: IoU 500 / 1500 with their union
  fill(pred, 2000, 400, 2);
  const tabletop::SceneScore strict = tabletop::scoreScene(gt, pred), s = tabletop::scoreScene(gt, pred, mosdParts());
  EXPECT_EQ(s.gt_segments, strict.gt_segments);
  EXPECT_EQ(s.matches, strict.matches);
  EXPECT_EQ(s.under_segmented, strict.under_segmented);
  EXPECT_EQ(s.under_segmented, 1u);
}

TEST(Metrics, FormatCountsNamesTheScores)
{
  tabletop::SegmentCounts c;
  c.gt_segments = 4;
  c.pred_segments = 5;
  c.matches = 4;
  c.under_segmented = 1;
  const std::string line = tabletop::formatCounts(c);
  EXPECT_NE(line.find("P 0.800"), std::string::npos) << line;
  EXPECT_NE(line.find("R 1.000"), std::string::npos) << line;
  EXPECT_NE(line.find("F1 0.889"), std::string::npos) << line;
  EXPECT_NE(line.find("under 1"), std::string::npos) << line;
}

}  // namespace
