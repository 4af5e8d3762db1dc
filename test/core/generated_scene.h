/**
 * \file generated_scene.h
 * \brief Test-only helpers over the project's scene generator: the cloud as the pipeline takes it,
 * which ground-truth object a result object is, and which objects the camera sees whole.
 */
#pragma once

#include <tabletop_segmentation/stages.h>

#include <map>
#include <vector>

#include "scene/scene_generator.h"

namespace tabletop_test
{

/// The generated cloud as XYZRGB, and its ground-truth labels.
inline pcl::PointCloud<pcl::PointXYZRGB> colorCloud(const pcl::PointCloud<pcl::PointXYZRGBL>& in,
                                                    std::vector<uint32_t>& gt)
{
  pcl::PointCloud<pcl::PointXYZRGB> out;
  out.resize(in.size());
  out.width = in.width;
  out.height = in.height;
  out.is_dense = false;
  gt.resize(in.size());
  for (std::size_t i = 0; i < in.size(); ++i)
  {
    out[i].x = in[i].x, out[i].y = in[i].y, out[i].z = in[i].z;
    out[i].rgba = in[i].rgba;
    gt[i] = in[i].label;
  }
  return out;
}

/// The ground-truth label that most of the object's points carry, when its IoU with that
/// ground-truth segment is at least min_iou; else 0.
inline uint32_t matchTruth(const tabletop::ObjectInfo& o, const std::vector<uint32_t>& gt, double min_iou)
{
  std::map<uint32_t, std::size_t> counts;
  for (int i : o.indices) ++counts[gt[static_cast<std::size_t>(i)]];
  uint32_t best = 0;
  std::size_t best_n = 0;
  for (const auto& [label, n] : counts)
    if (label >= tabletop::scene::kFirstObjectLabel && n > best_n) best = label, best_n = n;
  if (best == 0) return 0;
  std::size_t truth_n = 0;
  for (uint32_t l : gt) truth_n += l == best;
  const double iou = double(best_n) / double(o.indices.size() + truth_n - best_n);
  return iou >= min_iou ? best : 0;
}

/// True when the camera sees the object whole: alone in the world (no noise), it covers no
/// image border pixel, and in the scene at least `min_fraction` of those pixels are its own.
inline bool seenWhole(const tabletop::scene::Scene& s, std::size_t object_index, double min_fraction = 0.95)
{
  tabletop::scene::World alone = s.world;
  alone.objects = {s.world.objects[object_index]};
  tabletop::scene::RenderSpec clean;
  clean.noise = false;
  clean.nan_holes = false;
  const tabletop::scene::Scene a = tabletop::scene::render(alone, s.camera, clean);
  const uint32_t label = s.world.objects[object_index].label;
  const int w = static_cast<int>(a.cloud.width), h = static_cast<int>(a.cloud.height);
  std::size_t alone_n = 0, both = 0;
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u)
    {
      const std::size_t i = static_cast<std::size_t>(v) * w + u;
      if (a.cloud[i].label != label) continue;
      if (u == 0 || v == 0 || u == w - 1 || v == h - 1) return false;
      ++alone_n;
      both += s.cloud[i].label == label;
    }
  return alone_n > 0 && double(both) >= min_fraction * double(alone_n);
}

}  // namespace tabletop_test
