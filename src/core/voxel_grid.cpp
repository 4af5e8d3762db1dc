#include <tabletop_segmentation/stages.h>

#include "grid.h"
#include "point_access.h"

namespace tabletop
{

template <typename PointT>
void voxelGrid(const pcl::PointCloud<PointT>& input, const VoxelGridParams& params, VoxelGridResult<PointT>& out)
{
  validate(params);
  const std::size_t n = input.size();
  out.cloud.clear();
  out.cloud.header = input.header;
  out.cloud.sensor_origin_ = input.sensor_origin_;
  out.cloud.sensor_orientation_ = input.sensor_orientation_;
  out.point_to_voxel.assign(n, -1);
  out.invalid_points = 0;

  if (!params.enabled)
  {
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

  struct Acc
  {
    double x = 0, y = 0, z = 0;
    uint32_t r = 0, g = 0, b = 0, a = 0;
    float intensity = 0;
    int count = 0;
  };
  // Thread-local scratch reused across frames: no allocation once warmed up.
  struct MapTag;
  detail::CellMap& map = detail::threadScratch<detail::CellMap, MapTag>();
  struct AccTag;
  std::vector<Acc>& acc = detail::threadScratch<std::vector<Acc>, AccTag>();
  // Sized for a typical frame (grows when needed); small enough to stay in cache.
  map.reset(std::min<std::size_t>(n / 16 + 64, 16384));
  acc.clear();

  const Eigen::Vector3d inv(1.0 / params.leaf_x, 1.0 / params.leaf_y, 1.0 / params.leaf_z);
  // Organized clouds: a point usually shares its voxel with its left or upper neighbour, so
  // those two are checked before the hash table (most lookups never reach it).
  const std::size_t width = (input.height > 1 && input.width > 0) ? input.width : 0;
  struct RowCellTag;
  struct RowVoxelTag;
  std::vector<detail::Cell>& row_cell = detail::threadScratch<std::vector<detail::Cell>, RowCellTag>();
  std::vector<int32_t>& row_voxel = detail::threadScratch<std::vector<int32_t>, RowVoxelTag>();
  if (width)
  {
    row_cell.assign(width, detail::Cell{});
    row_voxel.assign(width, -1);
  }
  detail::Cell last{};
  int32_t last_voxel = -1;
  // The voxel of the current run of points (same cell as the point before) is accumulated in
  // `run` and written back when the run ends: same additions in the same order as straight into
  // acc[v], without a store-to-load round trip per point.
  Acc run;
  auto endRun = [&] {
    if (last_voxel >= 0)
      acc[last_voxel] = run;
    last_voxel = -1;
  };
  std::size_t col = 0;  // i % width, without a division per point
  for (std::size_t i = 0; i < n; ++i, col = (width && col + 1 == width) ? 0 : col + 1)
  {
    const PointT& p = input[i];
    detail::Cell c;
    if (!detail::cellOf(p.x, p.y, p.z, inv, c))
    {
      ++out.invalid_points;
      if (width)
        row_voxel[col] = -1;
      endRun();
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
          acc.emplace_back();
      }
      last = c;
      last_voxel = v;
      run = acc[v];
    }
    if (width)
    {
      row_cell[col] = c;
      row_voxel[col] = last_voxel;
    }
    run.x += p.x;
    run.y += p.y;
    run.z += p.z;
    if constexpr (detail::hasColor<PointT>())
    {
      run.r += p.r;
      run.g += p.g;
      run.b += p.b;
      run.a += p.a;
    }
    if constexpr (detail::hasIntensity<PointT>())
      run.intensity += p.intensity;
    ++run.count;
    out.point_to_voxel[i] = last_voxel;
  }
  endRun();

  // Compact: keep voxels with enough points, in order of first appearance (deterministic).
  std::vector<int32_t> remap(acc.size(), -1);
  out.cloud.reserve(acc.size());
  for (std::size_t v = 0; v < acc.size(); ++v)
  {
    const Acc& a = acc[v];
    if (a.count < params.min_points_per_voxel)
      continue;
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
    if constexpr (detail::hasIntensity<PointT>())
      q.intensity = static_cast<float>(a.intensity * inv_n);
    out.cloud.push_back(q);
  }
  for (int& v : out.point_to_voxel)
    if (v >= 0)
      v = remap[v];
  out.cloud.width = static_cast<uint32_t>(out.cloud.size());
  out.cloud.height = 1;
  out.cloud.is_dense = true;
}

#define TABLETOP_INSTANTIATE(T) \
  template void voxelGrid<T>(const pcl::PointCloud<T>&, const VoxelGridParams&, VoxelGridResult<T>&);
TABLETOP_FOR_ALL_TYPES(TABLETOP_INSTANTIATE)
#undef TABLETOP_INSTANTIATE

}  // namespace tabletop
