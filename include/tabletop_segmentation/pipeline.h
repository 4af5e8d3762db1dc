/**
 * \file pipeline.h
 * \brief TabletopPipeline: the one place that chains the core stages. The offline tools, the
 * composite nodelet and (stage by stage) the chain nodelets all go through it.
 */
#pragma once

#include <tabletop_segmentation/params.h>
#include <tabletop_segmentation/stages.h>

#include <string>
#include <vector>

namespace tabletop
{

/// \brief Wall time of one stage, milliseconds.
struct StageTiming
{
  std::string name;
  double ms = 0.0;
};

/// \brief Everything the pipeline produced for one input cloud, intermediates included.
template <typename PointT>
struct PipelineResult
{
  using PointNT = typename WithNormal<PointT>::type;

  VoxelGridResult<PointT> voxels;          ///< downsampled input + point-to-voxel map
  pcl::PointCloud<PointT> cropped;         ///< voxels inside the crop box
  pcl::PointCloud<PointNT> normals;        ///< cropped points with normals; the indices below refer to it
  TablePlane plane;                        ///< inliers index into normals
  TableHull hull;
  std::vector<int> above;                  ///< prism: indices into normals
  std::vector<std::vector<int>> clusters;  ///< indices into normals, largest first
  std::vector<uint32_t> labels;            ///< per input point: 0 or object label 1..N (full resolution)
  std::vector<ObjectInfo> objects;         ///< label i+1 is objects[i]
  std::vector<StageTiming> timings;        ///< in pipeline order
  double total_ms = 0.0;
  std::string status;                      ///< "ok" or why the result is empty ("empty input", "no table: ...")
};

/// \brief Per-input-point labels from per-voxel labels: label of the point's voxel, but 0 for
/// points lower than min_height above the table (so table points in a mixed voxel stay table).
template <typename PointT>
void propagateLabels(const pcl::PointCloud<PointT>& input, const std::vector<int>& point_to_voxel,
                     const std::vector<uint32_t>& voxel_labels, const TablePlane& plane, float min_height,
                     std::vector<uint32_t>& labels);

/// \brief Same as propagateLabels, for callers that only have the labelled voxel centroids
/// (the chain's last stage): each input point takes the label of the voxel centroid in its grid
/// cell (cell edges leaf_x/y/z, as in the voxel grid).
template <typename PointT, typename PointVT>
void propagateLabelsByGrid(const pcl::PointCloud<PointT>& input, const pcl::PointCloud<PointVT>& labelled_voxels,
                           const std::vector<uint32_t>& voxel_labels, const VoxelGridParams& grid,
                           const TablePlane& plane, float min_height, std::vector<uint32_t>& labels);

/// \brief The whole chain: voxel grid -> crop -> normals -> table plane -> hull -> prism ->
/// clusters (+ refinement) -> full-resolution labels -> object properties.
class TabletopPipeline
{
public:
  /// Validates params (throws InvalidParameter).
  explicit TabletopPipeline(const PipelineParams& params = PipelineParams());

  /// Validates, then replaces the parameters (throws InvalidParameter, keeping the old ones).
  void setParams(const PipelineParams& params);
  const PipelineParams& params() const { return params_; }

  /// Runs every stage. Never throws for bad data: empty / all-NaN / no table give empty
  /// objects and all-zero labels, with status saying why. out.labels has input.size() entries.
  template <typename PointT>
  void process(const pcl::PointCloud<PointT>& input, PipelineResult<PointT>& out) const;

private:
  PipelineParams params_;
};

}  // namespace tabletop
