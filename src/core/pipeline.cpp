#include <tabletop_segmentation/pipeline.h>

#include <algorithm>
#include <chrono>
#include <climits>

#include "grid.h"
#include "point_access.h"

namespace tabletop
{

template <typename PointT>
void propagateLabels(const pcl::PointCloud<PointT>& input, const std::vector<int>& point_to_voxel,
                     const std::vector<uint32_t>& voxel_labels, const TablePlane& plane, float min_height,
                     std::vector<uint32_t>& labels)
{
  labels.assign(input.size(), 0u);
  if (point_to_voxel.size() != input.size()) return;
  const Eigen::Vector3f n = plane.coefficients.head<3>();
  const float d = plane.coefficients[3];
  for (std::size_t i = 0; i < input.size(); ++i)
  {
    const int v = point_to_voxel[i];
    if (v < 0 || static_cast<std::size_t>(v) >= voxel_labels.size()) continue;
    const uint32_t l = voxel_labels[v];
    if (l == 0) continue;
    const PointT& p = input[i];
    if (n.x() * p.x + n.y() * p.y + n.z() * p.z + d < min_height) continue;
    labels[i] = l;
  }
}

template <typename PointT, typename PointVT>
void propagateLabelsByGrid(const pcl::PointCloud<PointT>& input, const pcl::PointCloud<PointVT>& labelled_voxels,
                           const std::vector<uint32_t>& voxel_labels, const VoxelGridParams& grid,
                           const TablePlane& plane, float min_height, std::vector<uint32_t>& labels)
{
  labels.assign(input.size(), 0u);
  if (labelled_voxels.size() != voxel_labels.size()) return;
  const Eigen::Vector3d inv(1.0 / grid.leaf_x, 1.0 / grid.leaf_y, 1.0 / grid.leaf_z);
  detail::CellMap map;
  map.reset(labelled_voxels.size());
  detail::Cell lo{INT32_MAX, INT32_MAX, INT32_MAX}, hi{INT32_MIN, INT32_MIN, INT32_MIN};
  for (std::size_t v = 0; v < labelled_voxels.size(); ++v)
  {
    detail::Cell c;
    const PointVT& p = labelled_voxels[v];
    if (voxel_labels[v] == 0 || !detail::cellOf(p.x, p.y, p.z, inv, c)) continue;
    bool inserted;
    map.findOrInsert(c, static_cast<int32_t>(voxel_labels[v]), inserted);
    lo = {std::min(lo.x, c.x), std::min(lo.y, c.y), std::min(lo.z, c.z)};
    hi = {std::max(hi.x, c.x), std::max(hi.y, c.y), std::max(hi.z, c.z)};
  }
  if (map.size() == 0) return;
  const Eigen::Vector3f n = plane.coefficients.head<3>();
  const float d = plane.coefficients[3];
  // Cheapest test first: the table and everything under it (most of a frame) fail the height
  // test; then the labelled voxels' bounding box; the hash only for what is left, and a point
  // usually falls in the same cell as the one before it (organized clouds).
  detail::Cell last{INT32_MIN, INT32_MIN, INT32_MIN};
  int32_t last_label = -1;
  for (std::size_t i = 0; i < input.size(); ++i)
  {
    const PointT& p = input[i];
    if (!(n.x() * p.x + n.y() * p.y + n.z() * p.z + d >= min_height))  // also NaN
      continue;
    detail::Cell c;
    if (!detail::cellOf(p.x, p.y, p.z, inv, c)) continue;
    if (c.x < lo.x || c.y < lo.y || c.z < lo.z || c.x > hi.x || c.y > hi.y || c.z > hi.z) continue;
    if (!(c == last))
    {
      last = c;
      last_label = map.find(c);
    }
    if (last_label > 0) labels[i] = static_cast<uint32_t>(last_label);
  }
}

TabletopPipeline::TabletopPipeline(const PipelineParams& params) : steps_(StepList::defaults(params)) {}

TabletopPipeline::TabletopPipeline(StepList steps) : steps_(std::move(steps))
{
  steps_.check();
}

void TabletopPipeline::setParams(const PipelineParams& params)
{
  steps_ = StepList::defaults(params);
}

void TabletopPipeline::setSteps(StepList steps)
{
  steps.check();
  steps_ = std::move(steps);
}

template <typename PointT>
void TabletopPipeline::run(Frame<PointT>& frame) const
{
  for (const Step& step : steps_.steps()) runStep(step, frame);
  finishFrame(frame);
}

namespace
{

/// The frame's piece, moved out when nobody else holds it (the runner made it), else copied.
template <class T>
void take(std::shared_ptr<const T>& piece, T& out)
{
  if (!piece)
    out = T();
  else if (piece.use_count() == 1)
    out = std::move(const_cast<T&>(*piece));  // made non-const by make_shared in the step
  else
    out = *piece;
  piece.reset();
}

template <class T>
std::shared_ptr<const T> orEmpty(const std::shared_ptr<const T>& p)
{
  return p ? p : std::make_shared<const T>();
}

}  // namespace

template <typename PointT>
void TabletopPipeline::process(const std::shared_ptr<const pcl::PointCloud<PointT>>& input,
                               PipelineResult<PointT>& out) const
{
  const auto start = std::chrono::steady_clock::now();
  Frame<PointT> f = Frame<PointT>::begin(input);
  for (const Step& step : steps_.steps())
  {
    if (step.type == StepType::Normals && !f.stopped) out.cropped = f.points;
    runStep(step, f);
  }
  finishFrame(f);
  if (!f.normals) out.cropped = f.points;
  out.cropped = orEmpty(out.cropped);
  out.voxels = orEmpty(f.voxels);
  out.normals = orEmpty(f.normals);
  take(f.plane, out.plane);
  take(f.hull, out.hull);
  take(f.selection, out.above);
  take(f.more_planes, out.more_planes);
  take(f.more_hulls, out.more_hulls);
  take(f.more_selections, out.more_above);
  take(f.clusters, out.clusters);
  take(f.labels, out.labels);
  take(f.objects, out.objects);
  take(f.primitives, out.primitives);
  take(f.table_primitive, out.table_primitive);
  take(f.ids, out.ids);
  take(f.meshes, out.meshes);
  out.timings = std::move(f.timings);
  out.status = f.status;
  out.total_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

template <typename PointT>
void TabletopPipeline::process(const pcl::PointCloud<PointT>& input, PipelineResult<PointT>& out) const
{
  // Held without ownership: the caller's cloud outlives this call.
  process(std::shared_ptr<const pcl::PointCloud<PointT>>(&input, [](const pcl::PointCloud<PointT>*) {}), out);
}

#define TABLETOP_INSTANTIATE(T)                                                                                      \
  template void TabletopPipeline::process<T>(const pcl::PointCloud<T>&, PipelineResult<T>&) const;                   \
  template void TabletopPipeline::process<T>(const std::shared_ptr<const pcl::PointCloud<T>>&, PipelineResult<T>&)   \
      const;                                                                                                         \
  template void TabletopPipeline::run<T>(Frame<T>&) const;                                                           \
  template void propagateLabels<T>(const pcl::PointCloud<T>&, const std::vector<int>&, const std::vector<uint32_t>&, \
                                   const TablePlane&, float, std::vector<uint32_t>&);
TABLETOP_FOR_INPUT_TYPES(TABLETOP_INSTANTIATE)
#undef TABLETOP_INSTANTIATE

// Every full-resolution type with every voxel type: the clusters nodelet may get its labelled voxels
// from another normal estimator (e.g. PointNormal voxels for an XYZRGB input).
#define TABLETOP_INSTANTIATE_GRID(T, V)                                                                              \
  template void propagateLabelsByGrid<T, V>(const pcl::PointCloud<T>&, const pcl::PointCloud<V>&,                    \
                                            const std::vector<uint32_t>&, const VoxelGridParams&, const TablePlane&, \
                                            float, std::vector<uint32_t>&);
#define TABLETOP_INSTANTIATE_GRID_XYZ(V) TABLETOP_INSTANTIATE_GRID(pcl::PointXYZ, V)
#define TABLETOP_INSTANTIATE_GRID_XYZRGB(V) TABLETOP_INSTANTIATE_GRID(pcl::PointXYZRGB, V)
#define TABLETOP_INSTANTIATE_GRID_XYZI(V) TABLETOP_INSTANTIATE_GRID(pcl::PointXYZI, V)
TABLETOP_FOR_ALL_TYPES(TABLETOP_INSTANTIATE_GRID_XYZ)
TABLETOP_FOR_ALL_TYPES(TABLETOP_INSTANTIATE_GRID_XYZRGB)
TABLETOP_FOR_ALL_TYPES(TABLETOP_INSTANTIATE_GRID_XYZI)
#undef TABLETOP_INSTANTIATE_GRID_XYZ
#undef TABLETOP_INSTANTIATE_GRID_XYZRGB
#undef TABLETOP_INSTANTIATE_GRID_XYZI
#undef TABLETOP_INSTANTIATE_GRID

}  // namespace tabletop
