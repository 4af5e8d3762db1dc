#include <tabletop_segmentation/stages.h>

#include <algorithm>

#include "grid.h"
#include "parallel.h"
#include "point_access.h"

namespace tabletop
{

namespace
{

constexpr std::size_t kMinPointsPerBand = 16384;
constexpr std::size_t kPrefetchBytes = 1024;

/// Sums of one voxel's points.
struct Acc
{
  double x = 0, y = 0, z = 0;
  uint32_t r = 0, g = 0, b = 0, a = 0;
  float intensity = 0;
  int count = 0;
  detail::Cell cell;

  void add(const Acc& o)
  {
    x += o.x, y += o.y, z += o.z;
    r += o.r, g += o.g, b += o.b, a += o.a;
    intensity += o.intensity;
    count += o.count;
  }
};

/// One band of the input: its points [begin, end), its voxels (numbered in order of first
/// appearance in the band) and, after the merge, each voxel's number in the merged list.
struct Band
{
  std::size_t begin = 0, end = 0;
  std::size_t invalid = 0;
  detail::CellMap map;
  std::vector<Acc> acc;
  std::vector<int32_t> to_merged;
  std::vector<detail::Cell> row_cell;
  std::vector<int32_t> row_voxel;
};

/// Accumulates the points of one band; point_to_voxel[i] = the band's voxel number of point i, or -1.
template <typename PointT>
void scanBand(const pcl::PointCloud<PointT>& input, std::size_t width, const Eigen::Vector3d& inv, Band& band,
              std::vector<int>& point_to_voxel)
{
  const std::size_t n = band.end - band.begin;
  // Sized for a typical frame (grows when needed); small enough to stay in cache.
  band.map.reset(std::min<std::size_t>(n / 16 + 64, 16384));
  band.acc.clear();
  band.invalid = 0;
  std::vector<Acc>& acc = band.acc;
  detail::CellMap& map = band.map;
  // Organized clouds: a point usually shares its voxel with its left or upper neighbour, so
  // those two are checked before the hash table (most lookups never reach it). A band starts at
  // the beginning of a row.
  std::vector<detail::Cell>& row_cell = band.row_cell;
  std::vector<int32_t>& row_voxel = band.row_voxel;
  if (width)
  {
    row_cell.assign(width, detail::Cell{});
    row_voxel.assign(width, -1);
  }
  detail::Cell last{};
  int32_t last_voxel = -1;
  // The voxel of the current run of points (same cell as the point before) is accumulated in
  // these locals and written back when the run ends: same additions in the same order as straight
  // into acc[v], without a store-to-load round trip per point. Field by field, not as an Acc: GCC
  // copies a whole Acc through a stack temporary whose mismatched store and load widths stalled the
  // loop (store forwarding) at every run's start and end.
  double run_x = 0, run_y = 0, run_z = 0;
  uint32_t run_r = 0, run_g = 0, run_b = 0, run_a = 0;
  float run_intensity = 0;
  int run_count = 0;
  auto endRun = [&]
  {
    if (last_voxel >= 0)
    {
      Acc& a = acc[last_voxel];
      a.x = run_x, a.y = run_y, a.z = run_z;
      if constexpr (detail::hasColor<PointT>()) a.r = run_r, a.g = run_g, a.b = run_b, a.a = run_a;
      if constexpr (detail::hasIntensity<PointT>()) a.intensity = run_intensity;
      a.count = run_count;
    }
    last_voxel = -1;
  };
  std::size_t col = 0;  // i % width, without a division per point
  for (std::size_t i = band.begin; i < band.end; ++i, col = (width && col + 1 == width) ? 0 : col + 1)
  {
    const PointT& p = input[i];
    // 1 KB ahead: the hardware prefetcher alone leaves this loop waiting on memory at the first load
    // of each point.
    if (i + kPrefetchBytes / sizeof(PointT) < band.end) __builtin_prefetch(&input[i + kPrefetchBytes / sizeof(PointT)]);
    detail::Cell c;
    if (!detail::cellOf(p.x, p.y, p.z, inv, c))
    {
      ++band.invalid;
      if (width) row_voxel[col] = -1;
      endRun();
      point_to_voxel[i] = -1;
      continue;
    }
    if (last_voxel < 0 || !(c == last))
    {
      endRun();
      int32_t v;
      if (width && row_voxel[col] >= 0 && c == row_cell[col])
        v = row_voxel[col];
      else
      {
        bool inserted;
        v = map.findOrInsert(c, static_cast<int32_t>(acc.size()), inserted);
        if (inserted)
        {
          acc.emplace_back();
          acc.back().cell = c;
        }
      }
      last = c;
      last_voxel = v;
      const Acc& a = acc[v];
      run_x = a.x, run_y = a.y, run_z = a.z;
      if constexpr (detail::hasColor<PointT>()) run_r = a.r, run_g = a.g, run_b = a.b, run_a = a.a;
      if constexpr (detail::hasIntensity<PointT>()) run_intensity = a.intensity;
      run_count = a.count;
    }
    if (width)
    {
      row_cell[col] = c;
      row_voxel[col] = last_voxel;
    }
    run_x += p.x;
    run_y += p.y;
    run_z += p.z;
    if constexpr (detail::hasColor<PointT>())
    {
      run_r += p.r;
      run_g += p.g;
      run_b += p.b;
      run_a += p.a;
    }
    if constexpr (detail::hasIntensity<PointT>()) run_intensity += p.intensity;
    ++run_count;
    point_to_voxel[i] = last_voxel;
  }
  endRun();
}

}  // namespace

template <typename PointT>
void voxelGrid(const pcl::PointCloud<PointT>& input, const VoxelGridParams& params, VoxelGridResult<PointT>& out)
{
  validate(params);
  const std::size_t n = input.size();
  out.cloud.clear();
  out.cloud.header = input.header;
  out.cloud.sensor_origin_ = input.sensor_origin_;
  out.cloud.sensor_orientation_ = input.sensor_orientation_;
  out.invalid_points = 0;

  if (!params.enabled)
  {
    out.point_to_voxel.assign(n, -1);
    for (std::size_t i = 0; i < n; ++i)
    {
      if (!detail::finiteXYZ(input[i]))
      {
        ++out.invalid_points;
        continue;
      }
      out.point_to_voxel[i] = static_cast<int>(out.cloud.size());
      out.cloud.push_back(input[i]);
    }
    out.cloud.width = static_cast<uint32_t>(out.cloud.size());
    out.cloud.height = 1;
    out.cloud.is_dense = true;
    return;
  }

  // The cloud is scanned in bands (row ranges of an organized cloud, index ranges otherwise), on
  // up to num_threads threads, each band with its own hash table; the bands are then merged in
  // order. Voxels come out in order of first appearance in the whole cloud, with the same points,
  // whatever the number of bands; only the centroid of a voxel that spans two bands is summed in
  // two parts (it may differ in the last bit from a one-band sum). One thread: one band.
  const int threads = detail::resolveThreads(params.num_threads);
  const std::size_t width = (input.height > 1 && input.width > 0) ? input.width : 0;
  const std::size_t rows = width ? input.height : n;  // an unorganized cloud: "rows" of one point
  const std::size_t bands =
      (threads > 1 && n >= 2 * kMinPointsPerBand)
          ? std::min<std::size_t>({static_cast<std::size_t>(threads), n / kMinPointsPerBand, rows})
          : 1;
  struct BandsTag;
  std::vector<Band>& band = detail::threadScratch<std::vector<Band>, BandsTag>(n);
  if (band.size() < bands) band.resize(bands);
  const std::size_t row_points = width ? width : 1;
  for (std::size_t b = 0; b < bands; ++b)
  {
    band[b].begin = rows * b / bands * row_points;
    band[b].end = rows * (b + 1) / bands * row_points;
  }
  const Eigen::Vector3d inv(1.0 / params.leaf_x, 1.0 / params.leaf_y, 1.0 / params.leaf_z);
  out.point_to_voxel.resize(n);  // every entry is written by its band
  detail::parallelFor(threads, static_cast<int>(bands),
                      [&](int b) { scanBand(input, width, inv, band[b], out.point_to_voxel); });

  // Merge: band 0's voxels keep their numbers; a later band's voxel joins the voxel of the same
  // cell from an earlier band, or is appended (so the order is that of first appearance).
  std::vector<Acc>& acc = band[0].acc;
  detail::CellMap& map = band[0].map;
  out.invalid_points = band[0].invalid;
  for (std::size_t b = 1; b < bands; ++b)
  {
    Band& bb = band[b];
    out.invalid_points += bb.invalid;
    bb.to_merged.resize(bb.acc.size());
    for (std::size_t v = 0; v < bb.acc.size(); ++v)
    {
      const Acc& a = bb.acc[v];
      bool inserted;
      const int32_t g = map.findOrInsert(a.cell, static_cast<int32_t>(acc.size()), inserted);
      if (inserted)
        acc.push_back(a);
      else
        acc[g].add(a);
      bb.to_merged[v] = g;
    }
  }

  // Compact: keep voxels with enough points.
  struct RemapTag;
  std::vector<int32_t>& remap = detail::threadScratch<std::vector<int32_t>, RemapTag>(acc.size());
  remap.assign(acc.size(), -1);
  out.cloud.reserve(acc.size());
  for (std::size_t v = 0; v < acc.size(); ++v)
  {
    const Acc& a = acc[v];
    if (a.count < params.min_points_per_voxel) continue;
    remap[v] = static_cast<int32_t>(out.cloud.size());
    PointT q;
    const double inv_n = 1.0 / a.count;
    q.x = static_cast<float>(a.x * inv_n);
    q.y = static_cast<float>(a.y * inv_n);
    q.z = static_cast<float>(a.z * inv_n);
    if constexpr (detail::hasColor<PointT>())
    {
      q.r = static_cast<uint8_t>(a.r / a.count);
      q.g = static_cast<uint8_t>(a.g / a.count);
      q.b = static_cast<uint8_t>(a.b / a.count);
      q.a = static_cast<uint8_t>(a.a / a.count);
    }
    if constexpr (detail::hasIntensity<PointT>()) q.intensity = static_cast<float>(a.intensity * inv_n);
    out.cloud.push_back(q);
  }
  // Band 0's numbers are final when no voxel was dropped: its pass is skipped (one band: no pass).
  const bool dropped = out.cloud.size() < acc.size();
  detail::parallelFor(threads, static_cast<int>(bands),
                      [&](int b)
                      {
                        if (b == 0 && !dropped) return;
                        const Band& bb = band[b];
                        int* v = out.point_to_voxel.data();
                        for (std::size_t i = bb.begin; i < bb.end; ++i)
                          if (v[i] >= 0) v[i] = remap[b == 0 ? v[i] : bb.to_merged[v[i]]];
                      });
  // The bands' tables are sized by voxels, which threadScratch's count of points does not see: a
  // cloud whose points mostly fall in voxels of their own (scattered or far-flung points) would
  // leave them sized for a voxel per point in this thread for good. They go once the stream's
  // frames no longer need them (the same rule, on the count of voxels).
  struct VoxelsTag;
  if (detail::threadScratch<detail::ScratchNeed, VoxelsTag>(0).outgrown(acc.size())) std::vector<Band>().swap(band);
  out.cloud.width = static_cast<uint32_t>(out.cloud.size());
  out.cloud.height = 1;
  out.cloud.is_dense = true;
}

#define TABLETOP_INSTANTIATE(T) \
  template void voxelGrid<T>(const pcl::PointCloud<T>&, const VoxelGridParams&, VoxelGridResult<T>&);
TABLETOP_FOR_ALL_TYPES(TABLETOP_INSTANTIATE)
#undef TABLETOP_INSTANTIATE

}  // namespace tabletop
