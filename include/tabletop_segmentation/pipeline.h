/**
 * \file pipeline.h
 * \brief TabletopPipeline: runs a step list (steps.h) on a cloud. The offline tools and the
 * composite nodelet go through it; the chain's step nodelets run the same steps one per nodelet.
 */
#pragma once

#include <tabletop_segmentation/params.h>
#include <tabletop_segmentation/stages.h>
#include <tabletop_segmentation/steps.h>

#include <memory>
#include <string>
#include <vector>

namespace tabletop
{

/// \brief Everything a list produced for one input cloud, intermediates included. The shared
/// pieces are never null after process() (empty when no step made them).
template <typename PointT>
struct PipelineResult
{
  using PointNT = typename WithNormal<PointT>::type;

  std::shared_ptr<const VoxelGridResult<PointT>> voxels;  ///< the last voxel grid's output + point-to-voxel map
  std::shared_ptr<const pcl::PointCloud<PointT>>
      cropped;  ///< the working cloud as the normals step got it (or at the end, without one)
  std::shared_ptr<const pcl::PointCloud<PointNT>> normals;  ///< the working cloud with normals; plane, above and
                                                            ///< clusters index it (cropped, without a normals step)
  TablePlane plane;                                         ///< inliers index into normals
  TableHull hull;
  std::vector<int> above;                    ///< prism: indices into normals
  std::vector<TablePlane> more_planes;       ///< surfaces after the table (max_surfaces > 1): entry k is surface k + 1
  std::vector<TableHull> more_hulls;         ///< their hulls (as more_planes, once a hull step ran)
  std::vector<std::vector<int>> more_above;  ///< their prisms: indices into normals (the table's is `above`)
  std::vector<std::vector<int>> clusters;    ///< indices into normals, largest first
  std::vector<uint32_t> labels;              ///< per input point: 0 or object label 1..N (full resolution)
  std::vector<ObjectInfo> objects;           ///< label i+1 is objects[i]
  std::vector<Primitive> primitives;         ///< a primitives step's, one per object (empty without one)
  Primitive table_primitive;                 ///< a primitives step's table box (type None without one)
  std::vector<TrackedId> ids;                ///< a track step's, one per object (empty without one)
  std::vector<TriangleMesh> meshes;          ///< a mesh step's, one per object (empty without one)
  std::vector<StageTiming> timings;          ///< in list order (clusters add "labels" and "objects")
  double total_ms = 0.0;
  std::string status;  ///< "ok", "ok (no objects)" or why the result is empty ("empty input", "no table: ...")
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

/// \brief Runs a step list (by default voxel grid -> crop -> normals -> table plane -> hull -> prism
/// -> clusters (+ refinement) -> full-resolution labels -> object properties).
class TabletopPipeline
{
public:
  /// \brief The default list with these parameters. Validates (throws InvalidParameter).
  explicit TabletopPipeline(const PipelineParams& params = PipelineParams());
  /// \brief Any checked list (throws InvalidParameter when it is not valid).
  explicit TabletopPipeline(StepList steps);

  /// \brief Validates, then makes the default list with these parameters (throws InvalidParameter,
  /// keeping the old list).
  void setParams(const PipelineParams& params);
  /// \brief Checks, then replaces the list (throws InvalidParameter, keeping the old one).
  void setSteps(StepList steps);
  const StepList& steps() const { return steps_; }

  /// \brief Runs every step. Never throws for bad data: empty / all-NaN / no table give empty
  /// objects and all-zero labels, with status saying why. out.labels has input.size() entries.
  /// Without a reducing step in the list (voxel grid, crop, ...) out.cropped is `input` itself, held
  /// without ownership: use the shared_ptr overload to keep the result past the input.
  template <typename PointT>
  void process(const pcl::PointCloud<PointT>& input, PipelineResult<PointT>& out) const;

  /// \brief process() of a shared input: the result may share it, no copy.
  template <typename PointT>
  void process(const std::shared_ptr<const pcl::PointCloud<PointT>>& input, PipelineResult<PointT>& out) const;

  /// \brief Every step on a frame, then finishFrame(): the same as process(), without the result struct.
  template <typename PointT>
  void run(Frame<PointT>& frame) const;

private:
  StepList steps_;
};

}  // namespace tabletop
