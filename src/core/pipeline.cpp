#include <tabletop_segmentation/pipeline.h>
#include <tabletop_segmentation/work_budget.h>

#include "grid.h"
#include "point_access.h"

#include <algorithm>
#include <chrono>
#include <climits>

namespace tabletop
{
namespace
{

class StageClock
{
public:
  explicit StageClock(std::vector<StageTiming>& t) : timings_(t), last_(std::chrono::steady_clock::now()) {}
  void lap(const char* name)
  {
    const auto now = std::chrono::steady_clock::now();
    timings_.push_back({name, std::chrono::duration<double, std::milli>(now - last_).count()});
    last_ = now;
  }

private:
  std::vector<StageTiming>& timings_;
  std::chrono::steady_clock::time_point last_;
};

}  // namespace

template <typename PointT>
void propagateLabels(const pcl::PointCloud<PointT>& input, const std::vector<int>& point_to_voxel,
                     const std::vector<uint32_t>& voxel_labels, const TablePlane& plane, float min_height,
                     std::vector<uint32_t>& labels)
{
  labels.assign(input.size(), 0u);
  if (point_to_voxel.size() != input.size())
    return;
  const Eigen::Vector3f n = plane.coefficients.head<3>();
  const float d = plane.coefficients[3];
  for (std::size_t i = 0; i < input.size(); ++i)
  {
    const int v = point_to_voxel[i];
    if (v < 0 || static_cast<std::size_t>(v) >= voxel_labels.size())
      continue;
    const uint32_t l = voxel_labels[v];
    if (l == 0)
      continue;
    const PointT& p = input[i];
    if (n.x() * p.x + n.y() * p.y + n.z() * p.z + d < min_height)
      continue;
    labels[i] = l;
  }
}

template <typename PointT, typename PointVT>
void propagateLabelsByGrid(const pcl::PointCloud<PointT>& input, const pcl::PointCloud<PointVT>& labelled_voxels,
                           const std::vector<uint32_t>& voxel_labels, const VoxelGridParams& grid,
                           const TablePlane& plane, float min_height, std::vector<uint32_t>& labels)
{
  labels.assign(input.size(), 0u);
  if (labelled_voxels.size() != voxel_labels.size())
    return;
  const Eigen::Vector3d inv(1.0 / grid.leaf_x, 1.0 / grid.leaf_y, 1.0 / grid.leaf_z);
  detail::CellMap map;
  map.reset(labelled_voxels.size());
  detail::Cell lo{INT32_MAX, INT32_MAX, INT32_MAX}, hi{INT32_MIN, INT32_MIN, INT32_MIN};
  for (std::size_t v = 0; v < labelled_voxels.size(); ++v)
  {
    detail::Cell c;
    const PointVT& p = labelled_voxels[v];
    if (voxel_labels[v] == 0 || !detail::cellOf(p.x, p.y, p.z, inv, c))
      continue;
    bool inserted;
    map.findOrInsert(c, static_cast<int32_t>(voxel_labels[v]), inserted);
    lo = {std::min(lo.x, c.x), std::min(lo.y, c.y), std::min(lo.z, c.z)};
    hi = {std::max(hi.x, c.x), std::max(hi.y, c.y), std::max(hi.z, c.z)};
  }
  if (map.size() == 0)
    return;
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
    if (!detail::cellOf(p.x, p.y, p.z, inv, c))
      continue;
    if (c.x < lo.x || c.y < lo.y || c.z < lo.z || c.x > hi.x || c.y > hi.y || c.z > hi.z)
      continue;
    if (!(c == last))
    {
      last = c;
      last_label = map.find(c);
    }
    if (last_label > 0)
      labels[i] = static_cast<uint32_t>(last_label);
  }
}

TabletopPipeline::TabletopPipeline(const PipelineParams& params) : params_(params) { validate(params_); }

void TabletopPipeline::setParams(const PipelineParams& params)
{
  validate(params);
  params_ = params;
}

template <typename PointT>
void TabletopPipeline::process(const pcl::PointCloud<PointT>& input, PipelineResult<PointT>& out) const
{
  const PipelineParams& P = params_;
  const auto start = std::chrono::steady_clock::now();
  out.timings.clear();
  out.plane = TablePlane();
  out.hull = TableHull();
  out.above.clear();
  out.clusters.clear();
  out.objects.clear();
  out.labels.assign(input.size(), 0u);
  out.status = "ok";
  StageClock clock(out.timings);

  voxelGrid(input, P.voxel_grid, out.voxels);
  clock.lap("voxel_grid");

  // Crop the voxel centroids, remembering which voxel each kept point came from.
  const std::vector<int> kept = cropBoxIndices(out.voxels.cloud, P.crop);
  out.cropped.clear();
  out.cropped.header = input.header;
  out.cropped.sensor_origin_ = input.sensor_origin_;
  out.cropped.sensor_orientation_ = input.sensor_orientation_;
  out.cropped.reserve(kept.size());
  for (int v : kept)
    out.cropped.push_back(out.voxels.cloud[v]);
  out.cropped.width = static_cast<uint32_t>(out.cropped.size());
  out.cropped.height = 1;
  clock.lap("crop");

  estimateNormals(out.cropped, P.normals, out.normals, &input);
  clock.lap("normals");

  if (out.cropped.empty())
  {
    out.status = input.empty() ? "empty input" : "no valid points";
    out.total_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    return;
  }

  out.plane = segmentTablePlane(out.normals, P.plane);
  clock.lap("plane");
  if (!out.plane.found)
  {
    out.status = "no table: " + out.plane.reason;
    out.total_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    return;
  }

  out.hull = computeTableHull(out.normals, out.plane.inliers, out.plane, P.hull);
  clock.lap("hull");

  out.above = extractPrism(out.normals, out.plane, out.hull, P.prism);
  clock.lap("prism");

  if (!out.above.empty())  // (empty indices would mean "all points" to clusterObjects)
  {
    try
    {
      out.clusters = clusterObjects(out.normals, out.above, P.clusters, &out.plane);
    }
    catch (const OverBudget& e)  // an empty result that says why (work_budget.h)
    {
      out.clusters.clear();
      out.status = e.what();
    }
  }
  clock.lap("clusters");

  std::vector<uint32_t> voxel_labels(out.voxels.cloud.size(), 0u);
  for (std::size_t k = 0; k < out.clusters.size(); ++k)
    for (int i : out.clusters[k])
      voxel_labels[kept[i]] = static_cast<uint32_t>(k + 1);
  propagateLabels(input, out.voxels.point_to_voxel, voxel_labels, out.plane,
                  static_cast<float>(0.5 * P.prism.height_min), out.labels);
  clock.lap("labels");

  out.objects = computeObjects(input, out.labels, static_cast<uint32_t>(out.clusters.size()), out.plane, out.hull);
  clock.lap("objects");
  if (out.clusters.empty() && out.status == "ok")
    out.status = "ok (no objects)";
  out.total_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

#define TABLETOP_INSTANTIATE(T)                                                                                   \
  template void TabletopPipeline::process<T>(const pcl::PointCloud<T>&, PipelineResult<T>&) const;              \
  template void propagateLabels<T>(const pcl::PointCloud<T>&, const std::vector<int>&, const std::vector<uint32_t>&, \
                                   const TablePlane&, float, std::vector<uint32_t>&);
TABLETOP_FOR_INPUT_TYPES(TABLETOP_INSTANTIATE)
#undef TABLETOP_INSTANTIATE

// Every full-resolution type with every voxel type: the clusters nodelet may get its labelled voxels
// from another normal estimator (e.g. PointNormal voxels for an XYZRGB input).
#define TABLETOP_INSTANTIATE_GRID(T, V)                                                                           \
  template void propagateLabelsByGrid<T, V>(const pcl::PointCloud<T>&, const pcl::PointCloud<V>&,               \
                                            const std::vector<uint32_t>&, const VoxelGridParams&,               \
                                            const TablePlane&, float, std::vector<uint32_t>&);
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
